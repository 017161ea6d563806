//! `vbi sweep` and `vbi plot`: a sweep row equals an individual `vbi simulate` run evaluated
//! the same way, the low-speed DAF, resonance peaks near v = f1·d/i, and the figures; and the
//! CLI's handling of what a user may type: run limits, streaming, arguments and input files.

use std::path::{Path, PathBuf};
use std::process::Command;
use vbi::analysis::context::{first_frequency_hz, local_maxima, resonance_speeds};
use vbi::analysis::sweep::{
    evaluate, params_at_speed, read_csv, read_numeric_csv, run_sweep, static_midspan_deflection,
    SweepRow, SWEEP_CSV_HEADER,
};
use vbi::physics::Params;

const VBI: &str = env!("CARGO_BIN_EXE_vbi");

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("sweep-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn vbi(args: &[&str]) -> String {
    let out = Command::new(VBI).args(args).output().expect("run vbi");
    assert!(
        out.status.success(),
        "vbi {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs vbi expecting a failure; returns the exit code and stderr.
fn vbi_fails(args: &[&str]) -> (i32, String) {
    let out = Command::new(VBI).args(args).output().expect("run vbi");
    assert!(!out.status.success(), "vbi {args:?} succeeded");
    let code = out.status.code().unwrap_or(-1);
    (code, String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Runs vbi and returns its peak resident set size [KiB]: VmHWM from /proc/<pid>/status,
/// the high-water mark of the child's own address space, sampled until it exits. (The
/// ru_maxrss of wait4 or RUSAGE_CHILDREN would not do: exec carries the test process's own
/// peak over into the child's.)
fn vbi_peak_rss_kib(args: &[&str]) -> i64 {
    let mut child = Command::new(VBI)
        .args(args)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("run vbi");
    let status_file = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    loop {
        // Sampled before try_wait: a zombie's status has no VmHWM, a live one the peak so far.
        let text = std::fs::read_to_string(&status_file).unwrap_or_default();
        let hwm = text
            .lines()
            .find_map(|l| l.strip_prefix("VmHWM:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<i64>().ok());
        peak = peak.max(hwm.unwrap_or(0));
        if let Some(status) = child.try_wait().expect("wait for vbi") {
            assert!(status.success(), "vbi {args:?}: {status}");
            return peak;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + 1e-300
}

/// The extremes of a `vbi simulate` CSV, computed here independently of the library.
fn extremes_of_simulate_csv(path: &Path, w_static: f64) -> [f64; 9] {
    let t = read_numeric_csv(path).unwrap();
    let col = |n: &str| t.values(n).unwrap();
    let max = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let min = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let (w, q1, q2, a, m) = (
        col("w_mid"),
        col("Q1"),
        col("Q2"),
        col("a_mid"),
        col("M_mid"),
    );
    let abs_a: Vec<f64> = a.iter().map(|x| x.abs()).collect();
    [
        max(&w),
        min(&w),
        max(&q1),
        min(&q1),
        max(&q2),
        min(&q2),
        max(&abs_a),
        max(&m),
        max(&w) / w_static,
    ]
}

/// Each sweep row equals the extremes of `vbi simulate --set vehicle.speed=v --t-end t_end`
/// (default output interval = the internal step). Both CSVs print 13 significant digits, so
/// they agree to ~1e-12 relative; 1e-10 leaves room for the last printed digit only.
#[test]
fn sweep_rows_equal_individual_simulate_runs() {
    let dir = scratch("equal");
    let csv = dir.join("sweep.csv");
    let csv_s = csv.to_str().unwrap();
    vbi(&[
        "sweep",
        "--preset",
        "train-bridge",
        "--speeds",
        "40:120:40",
        "--free-vibration",
        "0.5",
        "--out",
        csv_s,
    ]);
    let header = std::fs::read_to_string(&csv).unwrap();
    assert!(header.starts_with(
        "speed,max_w_mid,min_w_mid,max_Q1,min_Q1,max_Q2,min_Q2,max_abs_a_mid,max_M_mid,daf"
    ));
    assert!(header.starts_with(SWEEP_CSV_HEADER));
    assert!(dir.join("sweep.summary.txt").exists());
    assert!(dir.join("sweep.summary.json").exists());
    let text = std::fs::read_to_string(dir.join("sweep.summary.txt")).unwrap();
    assert!(text.contains("NOT a Eurocode load model"), "{text}");

    let rows = read_csv(&csv).unwrap();
    assert_eq!(
        rows.iter().map(|r| r.speed).collect::<Vec<_>>(),
        [40.0, 80.0, 120.0]
    );
    let p = Params::preset("train-bridge").unwrap();
    let w_static = static_midspan_deflection(&p);
    for r in &rows {
        // The evaluated interval is the crossing plus the free vibration.
        assert!(close(r.t_end, (105.0 + 12.6) / r.speed + 0.5, 1e-14));
        let sim_csv = dir.join(format!("sim-{}.csv", r.speed));
        vbi(&[
            "simulate",
            "--preset",
            "train-bridge",
            "--set",
            &format!("vehicle.speed={}", r.speed),
            "--t-end",
            &format!("{}", r.t_end),
            "--out",
            sim_csv.to_str().unwrap(),
        ]);
        let e = extremes_of_simulate_csv(&sim_csv, w_static);
        let got = &r.values()[1..10];
        let names = SWEEP_CSV_HEADER.split(',').skip(1);
        for ((name, a), b) in names.zip(got).zip(e) {
            assert!(close(*a, b, 1e-10), "v = {}: {name} {a} vs {b}", r.speed);
        }
    }
}

/// At v = 1 m/s the crossing is quasi-static. DAF is defined against the whole weight at
/// mid-span, M·g·L³/(48EI); two axles d = 12.6 m apart give at most (both symmetric about
/// mid-span, a = (L − d)/2 from the supports) w = M·g·a(3L² − 4a²)/(48EI), i.e.
/// DAF → a(3L² − 4a²)/L³ = 0.9793 for L = 105 m. The dynamic part at 1 m/s is the vehicle's
/// bounce on entry and the beam's response to a load moving at α = v/(2 f1 L) = 0.003, both
/// well below 0.5 % of the static deflection: so DAF(1 m/s) is within 0.5 % of 0.9793, and
/// within 3 % of 1.
#[test]
fn low_speed_daf_tends_to_the_static_value() {
    let p = Params::preset("train-bridge").unwrap();
    let (l, d) = (p.beam.length, p.vehicle.wheelbase);
    let a = 0.5 * (l - d);
    let quasi_static = a * (3.0 * l * l - 4.0 * a * a) / l.powi(3);
    assert!((quasi_static - 0.9793).abs() < 1e-4);
    let r = evaluate(&params_at_speed(&p, 1.0).unwrap(), 2.0).unwrap();
    assert!(
        close(r.daf, quasi_static, 5e-3),
        "DAF {} vs {quasi_static}",
        r.daf
    );
    assert!((r.daf - 1.0).abs() < 0.03, "DAF {}", r.daf);
    // The contact forces hardly leave M·g/2.
    let half_weight = 0.5 * p.vehicle.mass * p.gravity;
    assert!(close(r.max_q1, half_weight, 1e-3) && close(r.min_q2, half_weight, 1e-3));
}

/// Around each predicted v_i = f1·d/i (i = 1, 2, 3) a sweep (±12 %, 1 % steps) has a
/// local maximum of max_w_mid within 4 % of v_i. Measured in 0.1–0.25 m/s sweeps: 18.0 vs
/// v_1 = 17.96, 6.0 vs v_3 = 5.99 m/s; around v_2 = 8.98 m/s the response rises over a broad
/// hump (8.3–10.1 m/s, two axles give a weak, wide resonance) with a notch at 9.0 m/s where
/// the time of the maximum jumps between the forced and the free phase, so its local maxima
/// sit at 8.7 (−3.1 %) and 9.5 (+5.8 %) m/s: hence 4 %, not the 0.3 % of i = 1 and 3.
#[test]
fn sweep_peaks_lie_near_the_predicted_resonance_speeds() {
    let p = Params::preset("train-bridge").unwrap();
    let f1 = first_frequency_hz(&p);
    assert!((f1 - 1.4252).abs() < 1e-3, "f1 = {f1}");
    let predicted = resonance_speeds(&p, 5.0);
    for r in predicted.iter().take(3) {
        let speeds: Vec<f64> = (0..=24)
            .map(|k| r.speed * (0.88 + 0.01 * k as f64))
            .collect();
        let rows: Vec<SweepRow> = run_sweep(&p, &speeds, 2.0, &|| {}).unwrap();
        let w: Vec<f64> = rows.iter().map(|x| x.max_w_mid).collect();
        let peaks: Vec<f64> = local_maxima(&w).iter().map(|&k| rows[k].speed).collect();
        assert!(
            peaks.iter().any(|v| (v - r.speed).abs() <= 0.04 * r.speed),
            "no peak within 4 % of v_{} = {} m/s; peaks at {peaks:?}",
            r.i,
            r.speed
        );
    }
}

fn assert_image(path: &Path, magic: &[u8]) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.starts_with(magic),
        "{} is not the expected format",
        path.display()
    );
    assert!(
        bytes.len() > 10_000,
        "{} has only {} bytes",
        path.display(),
        bytes.len()
    );
}

#[test]
fn figures_are_written() {
    const PNG: &[u8] = b"\x89PNG\r\n\x1a\n";
    let dir = scratch("figures");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (sweep_csv, sweep_png, sweep_png2) = (
        dir.join("sweep.csv"),
        dir.join("sweep.png"),
        dir.join("sweep-replot.png"),
    );
    vbi(&[
        "sweep",
        "--speeds",
        "20:200:30",
        "--free-vibration",
        "0.5",
        "--out",
        &s(&sweep_csv),
        "--plot",
        &s(&sweep_png),
    ]);
    assert_image(&sweep_png, PNG);
    vbi(&[
        "plot",
        "sweep",
        "--csv",
        &s(&sweep_csv),
        "--out",
        &s(&sweep_png2),
    ]);
    assert_image(&sweep_png2, PNG);

    let (sim_csv, hist_png) = (dir.join("sim.csv"), dir.join("history.png"));
    vbi(&["simulate", "--out", &s(&sim_csv)]);
    vbi(&[
        "plot",
        "history",
        "--csv",
        &s(&sim_csv),
        "--out",
        &s(&hist_png),
    ]);
    assert_image(&hist_png, PNG);

    let snap = dir.join("snapshot.png");
    vbi(&["plot", "snapshot", "--time", "1.0", "--out", &s(&snap)]);
    assert_image(&snap, PNG);

    let gif = dir.join("beam.gif");
    vbi(&["plot", "animate", "--frames", "8", "--out", &s(&gif)]);
    assert_image(&gif, b"GIF8");
}

/// `--t-end 1e7` for the Hyperloop needs ~1.2e11 internal steps: refused before anything
/// runs or is written, in one line naming the numbers and what lowers them, with exit code 2.
#[test]
fn simulate_refuses_a_run_over_the_work_limit_at_once() {
    let dir = scratch("work-limit");
    let out = dir.join("x.csv");
    let start = std::time::Instant::now();
    let (code, err) = vbi_fails(&[
        "simulate",
        "--preset",
        "hyperloop-tube",
        "--t-end",
        "1e7",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(start.elapsed().as_secs_f64() < 10.0);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for needle in [
        "internal steps",
        "--max-work 1e11",
        "--t-end",
        "solver.step",
        "beam.modes",
        "output interval does not change",
    ] {
        assert!(err.contains(needle), "{needle:?} missing: {err}");
    }
    assert!(!out.exists());
    // Too many rows (cheap steps, tiny output interval) is refused by the other limit.
    let (code, err) = vbi_fails(&[
        "simulate",
        "--set",
        "solver.step=1",
        "--t-end",
        "1e4",
        "--output-interval",
        "1e-3",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--max-rows 4e6") && err.contains("--output-interval"),
        "{err}"
    );
    // The limits can be raised and lowered.
    let (code, err) = vbi_fails(&[
        "simulate",
        "--max-work",
        "100",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--max-work 1e2"), "{err}");
}

/// Rows go to the file as they are computed: 10 times the end time (1e4 s and 1e5 s, one
/// row per second, 1e4 and 1e5 rows) leaves the peak RSS unchanged. Collecting the rows
/// first needs 112 bytes a row, +10 MB for the 1e5 s run (measured: 7.8 MB -> 18.8 MB for
/// 1e3 -> 1e5 rows). The shorter run lasts some 10 ms, so that the 1 ms sampling of the peak
/// sees it (a run of 1e3 s ended before the first sample).
#[test]
fn simulate_streams_rows_memory_does_not_grow_with_the_end_time() {
    let dir = scratch("streaming");
    let rss = |t_end: &str| {
        let out = dir.join(format!("t{t_end}.csv"));
        let kib = vbi_peak_rss_kib(&[
            "simulate",
            "--set",
            "solver.step=0.1",
            "--t-end",
            t_end,
            "--output-interval",
            "1",
            "--out",
            out.to_str().unwrap(),
        ]);
        let text = std::fs::read_to_string(&out).unwrap();
        let rows = text.lines().count() - 1;
        let last = text.lines().last().unwrap().split(',').next().unwrap();
        std::fs::remove_file(&out).ok();
        (kib, rows, last.parse::<f64>().unwrap())
    };
    let (short, rows_short, end_short) = rss("1e4");
    let (long, rows_long, end_long) = rss("1e5");
    assert_eq!((rows_short, rows_long), (10_001, 100_001));
    assert_eq!((end_short, end_long), (1e4, 1e5));
    eprintln!("peak RSS: t_end 1e4 s {short} KiB, t_end 1e5 s {long} KiB");
    // A process image is well over 1 MiB: less means no sample caught the run.
    assert!(short > 1024, "the sampling missed the run: {short} KiB");
    assert!(long - short < 2048, "{short} KiB -> {long} KiB");
}

/// A negative number is a value, not an unknown option: clap hands it to the flag's parser,
/// which refuses it naming the flag (exit code 2, one line).
#[test]
fn negative_numbers_are_refused_naming_the_flag() {
    let dir = scratch("negative");
    let out = dir.join("x.csv");
    let out = out.to_str().unwrap();
    let cases: &[(&[&str], &str, &str)] = &[
        (
            &["simulate", "--t-end", "-1", "--out", out],
            "--t-end",
            "-1",
        ),
        (&["simulate", "--t-end=-1", "--out", out], "--t-end", "-1"),
        (
            &["simulate", "--output-interval", "-1e-3", "--out", out],
            "--output-interval",
            "-1e-3",
        ),
        (
            &["simulate", "--max-work", "-5", "--out", out],
            "--max-work",
            "-5",
        ),
        (
            &[
                "sweep",
                "--speeds",
                "10:20:5",
                "--free-vibration",
                "-2",
                "--out",
                out,
            ],
            "--free-vibration",
            "-2",
        ),
        (
            &["sweep", "--speeds", "-10:20:5", "--out", out],
            "--speeds",
            "-10",
        ),
        (
            &["plot", "snapshot", "--time", "-0.5", "--out", out],
            "--time",
            "-0.5",
        ),
        (
            &["plot", "animate", "--t-end", "-3", "--out", out],
            "--t-end",
            "-3",
        ),
        (
            &["plot", "animate", "--frames", "-3", "--out", out],
            "--frames",
            "-3",
        ),
    ];
    for (args, flag, value) in cases {
        let (code, err) = vbi_fails(args);
        assert_eq!(code, 2, "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.contains(&format!("'{flag} <")) && err.contains(value),
            "{args:?}: {err}"
        );
        assert!(!err.contains("unexpected argument"), "{args:?}: {err}");
    }
    assert!(!Path::new(out).exists());
}

/// `--config` lays its keys over `--preset` (default train-bridge): a file holding only
/// `[vehicle] speed = 80` equals `--set vehicle.speed=80`, with any preset; a complete file
/// alone equals the preset it copies; an unknown key is refused naming it and the file.
#[test]
fn config_files_overlay_the_preset() {
    let dir = scratch("overlay");
    let path = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let speed = path("speed.toml");
    std::fs::write(&speed, "[vehicle]\nspeed = 80 # m/s\n").unwrap();
    let run = |out: &str, args: &[&str]| {
        let mut all = vec!["simulate", "--t-end", "0.3", "--out", out];
        all.extend_from_slice(args);
        vbi(&all);
        std::fs::read_to_string(out).unwrap()
    };
    for preset in ["train-bridge", "hyperloop-tube"] {
        let overlaid = run(&path("a.csv"), &["--preset", preset, "--config", &speed]);
        let set = run(
            &path("b.csv"),
            &["--preset", preset, "--set", "vehicle.speed=80"],
        );
        assert_eq!(overlaid, set, "{preset}");
    }
    let default = run(&path("a.csv"), &["--config", &speed]);
    assert_eq!(default, run(&path("b.csv"), &["--set", "vehicle.speed=80"]));
    // --set still applies last.
    let both = run(
        &path("a.csv"),
        &["--config", &speed, "--set", "vehicle.speed=90"],
    );
    assert_eq!(both, run(&path("b.csv"), &["--set", "vehicle.speed=90"]));

    let full = path("full.toml");
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    std::fs::copy(root.join("presets/thesis-appendix.toml"), &full).unwrap();
    assert_eq!(
        run(&path("a.csv"), &["--config", &full]),
        run(&path("b.csv"), &["--preset", "thesis-appendix"])
    );

    let typo = path("typo.toml");
    std::fs::write(&typo, "[vehicle]\nsped = 80\n").unwrap();
    let (code, err) = vbi_fails(&["simulate", "--config", &typo, "--out", &path("c.csv")]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains(&typo) && err.contains("unknown parameter 'vehicle.sped'"),
        "{err}"
    );
}

/// One boolean syntax: true/false in any letter case, in --set and as a TOML string; 1/0
/// and anything else are refused naming the parameter and the accepted spellings.
#[test]
fn booleans_are_true_or_false_in_any_case() {
    let dir = scratch("booleans");
    let path = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let run = |out: &str, args: &[&str]| {
        let mut all = vec!["simulate", "--t-end", "0.2", "--out", out];
        all.extend_from_slice(args);
        vbi(&all);
        std::fs::read_to_string(out).unwrap()
    };
    let partial = run(&path("p.csv"), &["--set", "contact.totalDerivative=false"]);
    let toml = path("c.toml");
    std::fs::write(&toml, "[contact]\ntotalDerivative = \"FALSE\"\n").unwrap();
    for args in [
        &["--set", "contact.totalDerivative=False"][..],
        &["--config", &toml],
    ] {
        assert_eq!(run(&path("x.csv"), args), partial, "{args:?}");
    }
    let total = run(&path("t.csv"), &["--set", "contact.totalDerivative=TRUE"]);
    assert_ne!(total, partial);
    for bad in ["1", "0", "yes"] {
        let set = format!("contact.totalDerivative={bad}");
        std::fs::write(&toml, format!("[contact]\ntotalDerivative = \"{bad}\"\n")).unwrap();
        for args in [
            &["simulate", "--set", &set, "--out", &path("y.csv")][..],
            &["simulate", "--config", &toml, "--out", &path("y.csv")],
        ] {
            let (code, err) = vbi_fails(args);
            assert_eq!(code, 1, "{err}");
            assert!(
                err.contains("contact.totalDerivative")
                    && err.contains(&format!("'{bad}'"))
                    && err.contains("true or false (any letter case; not 1 or 0)"),
                "{args:?}: {err}"
            );
        }
    }
}

/// Text meant for reading rounds to 12 significant digits and names what v_i is; the CSVs
/// keep every digit. 10.6 + 1·1.2 is 11.799999999999999 in binary.
#[test]
fn text_output_rounds_numbers_and_csv_keeps_them() {
    let dir = scratch("rounding");
    let out = dir.join("x.csv");
    let run = Command::new(VBI)
        .args(["simulate", "--t-end", "0.30000000000000004", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("(t_end 0.3 s, internal step 0.000438531085564 s)"),
        "{err}"
    );

    let csv = dir.join("sweep.csv");
    let text = vbi(&[
        "sweep",
        "--speeds",
        "10.6:11.8:1.2",
        "--free-vibration",
        "0.1",
        "--out",
        csv.to_str().unwrap(),
    ]);
    assert!(text.contains("Sweep 10.6..11.8 m/s"), "{text}");
    assert!(!text.contains("11.799999999999999"), "{text}");
    assert!(
        text.contains("Axle-spacing resonance speeds of mode 1, v_i = f1*d/i"),
        "{text}"
    );
    let rows = read_csv(&csv).unwrap();
    assert_eq!(rows[1].speed, 10.6 + 1.2);
    assert!(std::fs::read_to_string(&csv)
        .unwrap()
        .contains("\n11.799999999999999,"));
}

/// A file the user names may be anything: directories, devices and oversized files are
/// refused before a byte is read, naming the file (/dev/zero would otherwise be read
/// forever).
#[test]
fn user_files_must_be_regular_and_not_too_large() {
    let dir = scratch("user-files");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let big = dir.join("big.toml");
    // Sparse, so it costs no disk space.
    std::fs::File::create(&big)
        .unwrap()
        .set_len((16 << 20) + 1)
        .unwrap();
    let (d, png) = (s(&dir), s(&dir.join("x.png")));
    let out = s(&dir.join("x.csv"));
    let big = s(&big);
    let cases: Vec<(Vec<&str>, &str, &str)> = vec![
        (
            vec!["simulate", "--config", "/dev/zero", "--out", &out],
            "/dev/zero",
            "is a device",
        ),
        (
            vec!["simulate", "--config", &d, "--out", &out],
            &d,
            "is a directory",
        ),
        (
            vec!["simulate", "--config", &big, "--out", &out],
            &big,
            "more than the limit of 16 MiB",
        ),
        (
            vec!["plot", "history", "--csv", "/dev/zero", "--out", &png],
            "/dev/zero",
            "is a device",
        ),
        (
            vec!["plot", "sweep", "--csv", &d, "--out", &png],
            &d,
            "is a directory",
        ),
    ];
    for (args, file, needle) in &cases {
        let (code, err) = vbi_fails(args);
        assert_eq!(code, 1, "{args:?}: {err}");
        assert!(
            err.contains(file) && err.contains(needle),
            "{args:?}: {err}"
        );
    }
    assert!(!Path::new(&out).exists() && !Path::new(&png).exists());
}

/// A sweep's work is summed over its speeds and checked before any runs: 300 speeds with
/// 1e5 s of free vibration each need ~1e12 units.
#[test]
fn sweep_refuses_a_sweep_over_the_work_limit_at_once() {
    let dir = scratch("sweep-limit");
    let out = dir.join("s.csv");
    let start = std::time::Instant::now();
    let (code, err) = vbi_fails(&[
        "sweep",
        "--speeds",
        "1:300:1",
        "--free-vibration",
        "1e5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(start.elapsed().as_secs_f64() < 10.0);
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    for needle in [
        "300 speeds",
        "--max-work 1e11",
        "--free-vibration",
        "solver.step",
    ] {
        assert!(err.contains(needle), "{needle:?} missing: {err}");
    }
    assert!(!out.exists());
}
