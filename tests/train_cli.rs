//! `vbi trains` and `vbi simulate --train`: the listing, the CSV layout, and a one-car
//! `two-dof` train file reproducing `vbi simulate` of the same car.

use std::path::{Path, PathBuf};
use std::process::Command;

const VBI: &str = env!("CARGO_BIN_EXE_vbi");

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("train-cli-{name}"));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn vbi(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(VBI).args(args).output().expect("run vbi");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Header and rows of a CSV of numbers.
fn read(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

#[test]
fn trains_lists_the_built_in_trains() {
    let (ok, out, err) = vbi(&["trains"]);
    assert!(ok, "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines[0], "name,vehicles,axles,length_m,total_load_kN");
    for i in 1..=10 {
        assert!(
            lines
                .iter()
                .any(|l| l.starts_with(&format!("HSLM-A{i},1,"))),
            "HSLM-A{i}"
        );
    }
    // EN 1991-2 Annex E: HSLM-A1 has 50 axles of 170 kN, the last at 397.525 m.
    assert!(lines.contains(&"HSLM-A1,1,50,397.525,8500"), "{out}");
}

/// A one-car train of the preset's own car gives `vbi simulate`'s deflection and forces (the
/// same algorithm on the same grid: rounding only); axle 1 is the front axle (Q2).
#[test]
fn a_one_car_train_file_reproduces_simulate() {
    let dir = scratch("one-car");
    let p = vbi::physics::Params::preset("train-bridge").unwrap();
    let v = &p.vehicle;
    let file = dir.join("car.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"one car\"\n[[vehicle]]\nmodel = \"two-dof\"\noffset = 0\nmass = {:?}\ninertia = {:?}\nstiffness = {:?}\ndamping = {:?}\nwheelbase = {:?}\n",
            v.mass, v.inertia, v.stiffness, v.damping, v.wheelbase
        ),
    )
    .unwrap();
    let (car, train) = (dir.join("car.csv"), dir.join("train.csv"));
    let t_end = "2.5";
    let (ok, _, err) = vbi(&[
        "simulate",
        "--t-end",
        t_end,
        "--output-interval",
        "1e-3",
        "--out",
        car.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (ok, _, err) = vbi(&[
        "simulate",
        "--train",
        file.to_str().unwrap(),
        "--t-end",
        t_end,
        "--output-interval",
        "1e-3",
        "--out",
        train.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (hc, car) = read(&car);
    let (ht, train) = read(&train);
    assert_eq!(
        ht,
        [
            "time",
            "w_mid",
            "w_mid_rate",
            "a_mid",
            "M_mid",
            "V_mid",
            "axle[1].force",
            "axle[2].force",
            "vehicle[1].acceleration"
        ]
    );
    assert_eq!(car.len(), train.len());
    let col = |h: &[String], n: &str| h.iter().position(|x| x == n).unwrap();
    let pairs = [
        ("w_mid", "w_mid"),
        ("Q2", "axle[1].force"),
        ("Q1", "axle[2].force"),
        ("M_mid", "M_mid"),
    ];
    for (a, b) in pairs {
        let (i, j) = (col(&hc, a), col(&ht, b));
        let max = car.iter().map(|r| r[i].abs()).fold(0.0, f64::max);
        let diff = car
            .iter()
            .zip(&train)
            .map(|(r, s)| (r[i] - s[j]).abs())
            .fold(0.0, f64::max);
        assert!(diff <= 1e-9 * max, "{a} vs {b}: {diff:e} of {max:e}");
    }
}

#[test]
fn train_speed_sets_the_speed_and_is_refused_without_a_train() {
    let dir = scratch("speed");
    let out = dir.join("a.csv");
    let (ok, _, err) = vbi(&[
        "simulate",
        "--train",
        "HSLM-A1",
        "--set",
        "beam.length=15",
        "--set",
        "train.speed=100",
        "--t-end",
        "0.05",
        "--output-interval",
        "0.01",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    assert!(
        err.contains("speed 100 m/s") && err.contains("50 axles"),
        "{err}"
    );
    let (hdr, rows) = read(&out);
    assert_eq!(hdr.len(), 6 + 50 + 1);
    // Axles still off the beam carry their static load, 170 kN.
    assert!(
        (rows[0][6 + 49] - 170e3).abs() < 1e-6,
        "{}",
        rows[0][6 + 49]
    );
    let (ok, _, err) = vbi(&[
        "simulate",
        "--set",
        "train.speed=100",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("train.speed applies to a train"), "{err}");
    let (ok, _, err) = vbi(&[
        "simulate",
        "--train",
        "HSLM-A99",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("HSLM-A99"), "{err}");
}

/// Three axles as a CSV train (the `position,load` format).
fn three_axles(dir: &Path) -> PathBuf {
    let file = dir.join("three.csv");
    std::fs::write(&file, "position,load\n0,100000\n3,150000\n20,120000\n").unwrap();
    file
}

/// A sweep row is the extremes of `vbi simulate --train` at that speed over the same interval,
/// sampled the same way (every internal step).
#[test]
fn a_train_sweep_row_equals_a_simulate_run() {
    let dir = scratch("sweep-row");
    let train = three_axles(&dir);
    let sweep = dir.join("s.csv");
    let (ok, _, err) = vbi(&[
        "sweep",
        "--train",
        train.to_str().unwrap(),
        "--speeds",
        "50:50:1",
        "--free-vibration",
        "0.5",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (h, rows) = read(&sweep);
    assert_eq!(
        h.join(","),
        "speed,max_w_mid,min_w_mid,max_abs_a_mid,max_M_mid,max_axle_force,min_axle_force,daf,step,t_end"
    );
    let row = &rows[0];
    let t_end = row[9];
    assert!(
        (t_end - ((105.0 + 20.0) / 50.0 + 0.5)).abs() < 1e-12,
        "{t_end}"
    );
    let sim = dir.join("sim.csv");
    let (ok, _, err) = vbi(&[
        "simulate",
        "--train",
        train.to_str().unwrap(),
        "--set",
        "train.speed=50",
        "--t-end",
        &format!("{t_end:e}"),
        "--out",
        sim.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (_, hist) = read(&sim);
    let max_w = hist.iter().map(|r| r[1]).fold(f64::MIN, f64::max);
    let min_w = hist.iter().map(|r| r[1]).fold(f64::MAX, f64::min);
    let max_f = hist
        .iter()
        .flat_map(|r| r[6..9].iter().copied())
        .fold(f64::MIN, f64::max);
    // The CSV prints 13 significant digits.
    assert!(
        (max_w - row[1]).abs() <= 1e-11 * row[1].abs(),
        "{max_w} vs {}",
        row[1]
    );
    assert!(
        (min_w - row[2]).abs() <= 1e-11 * row[1].abs(),
        "{min_w} vs {}",
        row[2]
    );
    assert_eq!(max_f, 150e3);
    assert_eq!(row[5], 150e3);
}

/// At a crawl the response is quasi-static: the DAF tends to 1 as v falls (the dynamic increment
/// grows with α = v/(2·f₁·L), 0.0033 at 1 m/s on the train-bridge span; measured DAF 1.0127 at
/// 4 m/s, 1.0015 at 1 m/s, 1.0005 at 0.5 m/s). The quasi-static maximum is the exact influence
/// line, from which 5 modes differ by 7e-4 at most.
#[test]
fn a_crawling_train_has_a_daf_of_one() {
    let dir = scratch("crawl");
    let train = three_axles(&dir);
    let sweep = dir.join("s.csv");
    let (ok, _, err) = vbi(&[
        "sweep",
        "--train",
        train.to_str().unwrap(),
        "--speeds",
        "1:4:3",
        "--free-vibration",
        "0",
        "--out",
        sweep.to_str().unwrap(),
    ]);
    assert!(ok, "{err}");
    let (_, rows) = read(&sweep);
    let (slow, fast) = (rows[0][7], rows[1][7]);
    assert!((slow - 1.0).abs() < 3e-3, "DAF at 1 m/s: {slow}");
    assert!(
        fast - 1.0 > 2.0 * (slow - 1.0).abs(),
        "DAF at 4 m/s {fast}, at 1 m/s {slow}"
    );
}

/// `vbi plot history` draws a train's CSV: two panels (w_mid, a_mid) for moving forces, a third
/// with the leading and last axle forces for sprung vehicles (the PNG's height tells which).
#[test]
fn plot_history_draws_a_train_csv() {
    let dir = scratch("plot");
    let cases = [("HSLM-A1", 900u32), ("ICE3-Velaro-E", 1350)];
    for (name, height) in cases {
        let csv = dir.join(format!("{name}.csv"));
        let png = dir.join(format!("{name}.png"));
        let (ok, _, err) = vbi(&[
            "simulate",
            "--preset",
            "train-bridge",
            "--train",
            name,
            "--t-end",
            "1.0",
            "--output-interval",
            "0.01",
            "--out",
            csv.to_str().unwrap(),
        ]);
        assert!(ok, "{err}");
        let (ok, _, err) = vbi(&[
            "plot",
            "history",
            "--csv",
            csv.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ]);
        assert!(ok, "{name}: {err}");
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{name}");
        // IHDR: width and height, big-endian, at bytes 16..24.
        let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
        assert_eq!(h, height, "{name}: panels");
    }
}
