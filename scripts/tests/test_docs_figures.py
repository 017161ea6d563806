"""The figures of README.md and docs/*.md that the code produces quickly match a fresh run
(``scripts/docs_figures.py``), every relative link resolves, and the README's FMPy example runs.

When a test here fails because the code's results changed on purpose, regenerate the blocks with
``.venv/bin/python scripts/docs_figures.py --write`` and read the diff before committing it.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO_ROOT, SCRIPTS, _cargo
import docs_figures

DOCS = [REPO_ROOT / "README.md"] + sorted((REPO_ROOT / "docs").glob("*.md"))
LINK = re.compile(r"\]\(([^)\s]+)\)")


@pytest.fixture(scope="session")
def fmu_dir(fmu_path) -> Path:
    """The three FMUs (fmu-build writes them next to VehicleBridge.fmu)."""
    d = fmu_path.parent
    if not all((d / f"{m}.fmu").exists() for m in docs_figures.FMUS):
        _cargo("run", "--release", "-p", "fmu-build")
    return d


@pytest.fixture(scope="session")
def generated(vbi_bin, fmu_dir):
    return docs_figures.generate(vbi_bin, fmu_dir)


def copy_docs(dest: Path) -> Path:
    shutil.copy(REPO_ROOT / "README.md", dest / "README.md")
    shutil.copytree(REPO_ROOT / "docs", dest / "docs")
    return dest


def test_blocks_are_well_formed_and_every_generator_has_one():
    assert docs_figures.structure_problems(REPO_ROOT) == []


def test_generated_figures_match_a_fresh_run(generated):
    problems = docs_figures.compare(REPO_ROOT, generated)
    assert not problems, "\n".join(problems + docs_figures.diff_lines(REPO_ROOT, generated))


def test_numbers_may_differ_within_their_last_printed_digit():
    same = docs_figures.within_printed_digits
    assert same("| 2.5680675 | 8.9e-7 | N = 5 |", "| 2.5680676 | 9.0e-7 | N = 5 |")
    assert not same("| 2.5680675 |", "| 2.5680695 |")
    # One unit whose subtraction rounds above 1e-7 (by 6e-16) is still one unit.
    assert same("| 2.5680656 |", "| 2.5680655 |")
    assert not same("| 2.5680657 |", "| 2.5680655 |")
    assert not same("| 8.9e-7 |", "| 9.1e-7 |")
    assert not same("N = 5", "N = 6")  # integers are exact
    assert not same("| 1.0 | a |", "| 1.0 | b |")


def test_check_lists_a_changed_block_and_write_restores_it(generated, tmp_path):
    root = copy_docs(tmp_path)
    model = root / "docs" / "model.md"
    committed = model.read_text()
    body = next(m for m in docs_figures.blocks(committed) if m.group("name") == "presets")
    number = re.search(r"\d+\.\d{7}", body.group("body")).group(0)
    last = int(number[-1])

    def with_last_digit(d: int) -> str:
        start, end = body.span("body")
        return committed[:start] + body.group("body").replace(
            number, number[:-1] + str(d), 1) + committed[end:]

    model.write_text(with_last_digit((last + 1) % 10 if last < 9 else last - 1))
    assert docs_figures.compare(root, generated) == []
    model.write_text(with_last_digit((last + 5) % 10))
    assert docs_figures.compare(root, generated) == [
        "docs/model.md: block 'presets' differs from a fresh run (scripts/docs_figures.py --write)"]
    docs_figures.write(root, generated)
    assert model.read_text() == committed


def test_command_line_exit_codes(vbi_bin, fmu_dir, tmp_path):
    root = copy_docs(tmp_path)
    cmd = [sys.executable, str(SCRIPTS / "docs_figures.py"), "--root", str(root), "--vbi",
           str(vbi_bin), "--fmu-dir", str(fmu_dir), "--only", "parameters"]
    ok = subprocess.run(cmd, capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    model = root / "docs" / "model.md"
    model.write_text(model.read_text().replace("| `beam.modes` | – | 1 … 1000 |",
                                               "| `beam.modes` | – | 1 … 100 |"))
    bad = subprocess.run(cmd + ["--check"], capture_output=True, text=True)
    assert bad.returncode == 1 and "block 'parameters' differs" in bad.stderr, bad.stderr
    fixed = subprocess.run(cmd + ["--write"], capture_output=True, text=True)
    assert fixed.returncode == 0 and (REPO_ROOT / "docs" / "model.md").read_text() == \
        model.read_text(), fixed.stderr


def slug(heading: str) -> str:
    """GitHub's anchor for a Markdown heading."""
    return re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = re.sub(r"```.*?```", "", path.read_text(), flags=re.S)
    return {slug(m.group(1)) for m in re.finditer(r"^#+\s+(.*)$", text, flags=re.M)}


@pytest.mark.parametrize("doc", DOCS, ids=[str(d.relative_to(REPO_ROOT)) for d in DOCS])
def test_relative_links_resolve(doc):
    text = re.sub(r"```.*?```", "", doc.read_text(), flags=re.S)
    broken = []
    for target in LINK.findall(text):
        if re.match(r"[a-z]+:", target):
            continue
        path, _, anchor = target.partition("#")
        dest = (doc.parent / path).resolve() if path else doc
        if not dest.is_file() or REPO_ROOT.resolve() not in dest.parents:
            broken.append(target)
        elif anchor and dest.suffix == ".md" and anchor not in anchors(dest):
            broken.append(target)
    assert not broken, f"{doc.relative_to(REPO_ROOT)}: {broken}"


def test_readme_is_a_front_page_that_links_every_docs_page():
    readme = (REPO_ROOT / "README.md").read_text()
    assert len(readme.splitlines()) <= 150
    for page in sorted((REPO_ROOT / "docs").glob("*.md")):
        assert f"](docs/{page.name})" in readme, page.name
    for png in (REPO_ROOT / "docs" / "img").glob("*.png"):
        assert png.stat().st_size < 300_000, png


@pytest.mark.parametrize("page", ["README.md", "docs/check.md", "docs/cli.md"])
def test_the_check_example_is_typed_as_generated(page):
    """The worked example's command, typed in the pages, is the one whose numbers and figure
    docs_figures.py generates (CHECK_EXAMPLE), line continuations aside."""
    text = re.sub(r"\s*\\\n\s*", " ", (REPO_ROOT / page).read_text())
    assert "vbi check " + " ".join(docs_figures.CHECK_EXAMPLE) + " --out " in text, page


def test_readme_fmpy_example_runs(fmu_path, tmp_path):
    readme = (REPO_ROOT / "README.md").read_text()
    (code,) = [c for c in re.findall(r"```python\n(.*?)```", readme, flags=re.S)
               if '"target/fmu/VehicleBridge.fmu"' in c]
    script = tmp_path / "example.py"
    script.write_text(code.replace('"target/fmu/VehicleBridge.fmu"', repr(str(fmu_path))))
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, env={**os.environ, "MPLBACKEND": "Agg"}, timeout=120)
    assert out.returncode == 0, out.stderr
    assert re.fullmatch(r"peak w_mid = \d+\.\d{4} mm\n", out.stdout), out.stdout
    assert (tmp_path / "w_mid.png").stat().st_size > 1000


def test_readme_ssp_example_runs_the_whole_crossing(fmu_path, tmp_path):
    """The README's SSP example runs the bound parameter set (train-bridge) over its whole
    run (the stop time of the org.vbi.parameterSets annotation: crossing plus free
    vibration) and prints VehicleBridge.fmu's peak Q1 to its printed digits (FMPy passes no
    input derivatives; Bridge.fmu infers the loads' speed)."""
    import cosimulate as cs
    import make_ssp

    readme = (REPO_ROOT / "README.md").read_text()
    (code,) = [c for c in re.findall(r"```python\n(.*?)```", readme, flags=re.S)
               if "simulate_ssp" in c]
    ssp = make_ssp.make_ssp(tmp_path / "VehicleBridgeCoupled.ssp")
    bound = [d for d in make_ssp.parameter_sets(ssp).values() if d["bound"]][0]
    m = re.search(r"stop_time=([0-9.e-]+), step_size=([0-9.e-]+)", code)
    assert m and float(m.group(1)) == bound["stop_time"], code
    assert float(m.group(2)) == bound["step_size"], code
    script = tmp_path / "ssp_example.py"
    script.write_text(code.replace('"target/fmu/VehicleBridgeCoupled.ssp"', repr(str(ssp))))
    out = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    m = re.fullmatch(r"peak Q1 = (\d+\.\d) N\n", out.stdout)
    assert m, out.stdout
    step = bound["step_size"]
    ref = cs.reference(cs.parameter_values("train-bridge", []), step,
                       round(bound["stop_time"] / step) * step)
    assert abs(float(m.group(1)) - ref["Q1"].max()) <= 0.15, (m.group(1), ref["Q1"].max())
    assert f"peak Q1 {m.group(1)} N against {ref['Q1'].max():.1f} N" in readme
