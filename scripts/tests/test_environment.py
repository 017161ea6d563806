"""The tests find what the project installs from the project's own environment.

Tools from pip (``scripts/requirements.txt``) live next to ``sys.executable`` in ``.venv/bin``;
looking them up on PATH works only where somebody installed a second copy by hand. Only the
system tools that ``scripts/install_system_deps.sh`` installs may be looked up on PATH.
"""

from __future__ import annotations

import re

from conftest import REPO_ROOT, venv_tool

SYSTEM_TOOLS = {"xmllint", "valgrind", "nm", "cargo"}


def test_only_system_tools_are_looked_up_on_path():
    found = []
    for path in sorted((REPO_ROOT / "scripts").rglob("*.py")):
        for lineno, line in enumerate(path.read_text().splitlines(), 1):
            for name in re.findall(r"shutil\.which\(\s*[\"']([^\"']+)[\"']", line):
                if name not in SYSTEM_TOOLS:
                    found.append(f"{path.relative_to(REPO_ROOT)}:{lineno}: {name}")
    assert not found, "pip tools must come from venv_tool(), not PATH: " + "; ".join(found)


def test_pip_console_scripts_are_in_the_test_environment():
    assert venv_tool("fmutool").is_file(), venv_tool("fmutool")
    assert venv_tool("fmpy").is_file(), venv_tool("fmpy")
