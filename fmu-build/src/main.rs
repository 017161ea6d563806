//! Builds `target/fmu/<Model>.fmu` for every model of `vbi::models::REGISTRY`, or regenerates the
//! committed model descriptions.
//!
//! ```text
//! cargo run -p fmu-build                                 # build the release .so and pack the FMUs
//! cargo run -p fmu-build -- --write-model-description    # rewrite modelDescription/*.xml
//! cargo run -p fmu-build -- --check-model-description    # exit 1 if a committed XML is stale
//! ```
//!
//! Each FMU holds `modelDescription.xml`, `binaries/linux64/<modelIdentifier>.so` and
//! `documentation/index.html`, generated from the models' variable tables (`vbi::models`). All
//! FMUs carry the same shared library; `fmi2Instantiate` picks the model by the GUID.

use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};

use vbi::fmi2::{documentation_html, model_description_xml, ModelType};
use vbi::models::REGISTRY;

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Runs `cargo build --release --lib -p vbi --message-format=json` and returns the path of the
/// cdylib from the `compiler-artifact` message.
fn build_cdylib() -> Result<PathBuf, String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".to_string());
    let mut child = Command::new(cargo)
        .args([
            "build",
            "--release",
            "--lib",
            "-p",
            "vbi",
            "--message-format=json-render-diagnostics",
        ])
        .current_dir(workspace_root())
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .map_err(|e| format!("cannot run cargo: {e}"))?;
    let stdout = child.stdout.take().ok_or("no stdout from cargo")?;
    let mut lib = None;
    for line in BufReader::new(stdout).lines() {
        let line = line.map_err(|e| e.to_string())?;
        let Ok(msg) = serde_json::from_str::<serde_json::Value>(&line) else {
            continue;
        };
        if msg["reason"] != "compiler-artifact" || msg["target"]["name"] != "vbi" {
            continue;
        }
        if let Some(files) = msg["filenames"].as_array() {
            for f in files.iter().filter_map(|f| f.as_str()) {
                if f.ends_with(".so") {
                    lib = Some(PathBuf::from(f));
                }
            }
        }
    }
    let status = child.wait().map_err(|e| e.to_string())?;
    if !status.success() {
        return Err(format!("cargo build failed: {status}"));
    }
    lib.ok_or_else(|| "cargo reported no vbi cdylib (.so) artifact".to_string())
}

fn pack(model: &ModelType, so: &Path, fmu: &Path) -> Result<(), String> {
    use zip::write::SimpleFileOptions;
    let xml = model_description_xml(model)?;
    let html = documentation_html(model)?;
    let binary = std::fs::read(so).map_err(|e| format!("{}: {e}", so.display()))?;
    if let Some(dir) = fmu.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    let file = std::fs::File::create(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    let entries: [(String, &[u8]); 3] = [
        ("modelDescription.xml".to_string(), xml.as_bytes()),
        (format!("binaries/linux64/{}.so", model.identifier), &binary),
        ("documentation/index.html".to_string(), html.as_bytes()),
    ];
    for (name, data) in entries {
        zip.start_file(name.as_str(), opts)
            .map_err(|e| format!("{name}: {e}"))?;
        zip.write_all(data).map_err(|e| format!("{name}: {e}"))?;
    }
    zip.finish().map_err(|e| e.to_string())?;
    Ok(())
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>()
        .as_slice()
    {
        ["--write-model-description"] => {
            for model in &REGISTRY {
                let committed = workspace_root().join(model.committed_path());
                std::fs::write(&committed, model_description_xml(model)?)
                    .map_err(|e| format!("{}: {e}", committed.display()))?;
                println!("wrote {}", committed.display());
            }
            Ok(())
        }
        ["--check-model-description"] => {
            for model in &REGISTRY {
                let committed = workspace_root().join(model.committed_path());
                let on_disk = std::fs::read_to_string(&committed).unwrap_or_default();
                if on_disk == model_description_xml(model)? {
                    println!("{} is up to date", committed.display());
                } else {
                    return Err(format!(
                        "{} differs from the generated model description; run: cargo run -p fmu-build -- --write-model-description",
                        committed.display()
                    ));
                }
            }
            Ok(())
        }
        [] => {
            let so = build_cdylib()?;
            // <target>/release/libvbi.so -> <target>/fmu/VehicleBridge.fmu
            let target = so
                .parent()
                .and_then(Path::parent)
                .ok_or("unexpected artifact path")?;
            for model in &REGISTRY {
                let fmu = target.join("fmu").join(format!("{}.fmu", model.identifier));
                pack(model, &so, &fmu)?;
                println!("{}", fmu.display());
            }
            Ok(())
        }
        _ => Err("usage: fmu-build [--write-model-description | --check-model-description]".into()),
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("fmu-build: {e}");
            ExitCode::FAILURE
        }
    }
}
