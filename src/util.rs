//! Small helpers shared by the CLI and the analysis (and usable by the FMU layer): opening
//! files a user names, and numbers as people read them.

use std::fs::{File, Metadata};
use std::io::{Read, Take};
use std::path::Path;

/// Largest TOML file read (`--config`) [bytes]: 16 MiB, far above any configuration.
pub const MAX_TOML_BYTES: u64 = 16 << 20;
/// Largest CSV file read (`vbi plot` inputs) [bytes]: 2 GiB, above the ~1 GiB that
/// `vbi simulate` writes at its default row limit.
pub const MAX_CSV_BYTES: u64 = 2 << 30;

/// What a non-regular file is, for the message.
fn kind_of(md: &Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = md.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_char_device() || t.is_block_device() {
        "a device"
    } else if t.is_fifo() {
        "a pipe"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a regular file"
    }
}

fn check(path: &Path, md: &Metadata, max_bytes: u64) -> Result<(), String> {
    if !md.is_file() {
        return Err(format!(
            "{} is {}; expected a regular file",
            path.display(),
            kind_of(md)
        ));
    }
    if md.len() > max_bytes {
        return Err(format!(
            "{} is {} bytes, more than the limit of {} MiB for this file",
            path.display(),
            md.len(),
            display_number(max_bytes as f64 / (1u64 << 20) as f64)
        ));
    }
    Ok(())
}

/// Opens a file a user named, refusing anything that is not a regular file (a directory, a
/// device such as /dev/zero, a pipe) or is larger than `max_bytes`, before reading a byte;
/// messages name the file. The type is checked before opening (opening a pipe would block)
/// and again on the open file; reading stops at `max_bytes` even if the file grows.
pub fn open_user_file(path: &Path, max_bytes: u64) -> Result<Take<File>, String> {
    let cannot = |e: std::io::Error| format!("cannot read {}: {e}", path.display());
    check(path, &std::fs::metadata(path).map_err(cannot)?, max_bytes)?;
    let file = File::open(path).map_err(cannot)?;
    check(path, &file.metadata().map_err(cannot)?, max_bytes)?;
    Ok(file.take(max_bytes))
}

/// The whole text of a file a user named, checked by [`open_user_file`].
pub fn read_user_text(path: &Path, max_bytes: u64) -> Result<String, String> {
    let mut text = String::new();
    open_user_file(path, max_bytes)?
        .read_to_string(&mut text)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    Ok(text)
}

/// A number for text meant to be read, not parsed back: rounded to 12 significant digits
/// and printed in the shortest form of that value (11.799999999999999 → "11.8"), positional
/// for 1e-4 ≤ |x| < 1e15 and in exponent form otherwise; non-finite values as Rust prints
/// them. Machine-readable outputs (CSV, JSON) keep full precision instead.
pub fn display_number(x: f64) -> String {
    if !x.is_finite() || x == 0.0 {
        return format!("{x}");
    }
    let rounded: f64 = format!("{x:.11e}").parse().unwrap_or(x);
    if (1e-4..1e15).contains(&rounded.abs()) {
        format!("{rounded}")
    } else {
        format!("{rounded:e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_regular_files_within_the_limit_are_read() {
        let dir = std::env::temp_dir().join(format!("vbi-user-file-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let small = dir.join("small.toml");
        std::fs::write(&small, "gravity = 9.81\n").unwrap();
        assert_eq!(read_user_text(&small, 100).unwrap(), "gravity = 9.81\n");
        // Sparse: no disk space is used.
        let big = dir.join("big.toml");
        File::create(&big)
            .unwrap()
            .set_len(MAX_TOML_BYTES + 1)
            .unwrap();
        let cases = [
            (dir.as_path(), "is a directory"),
            (Path::new("/dev/zero"), "is a device"),
            (
                big.as_path(),
                "is 16777217 bytes, more than the limit of 16 MiB",
            ),
            (Path::new("/nonexistent/x.toml"), "cannot read"),
        ];
        for (path, needle) in cases {
            let err = read_user_text(path, MAX_TOML_BYTES).unwrap_err();
            assert!(
                err.contains(&path.display().to_string()) && err.contains(needle),
                "{err}"
            );
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn numbers_are_rounded_to_twelve_significant_digits() {
        assert_eq!(display_number(1.0 + 36.0 * 0.3), "11.8");
        assert_eq!(display_number(0.1 + 0.2), "0.3");
        assert_eq!(display_number(12.657226621066926), "12.6572266211");
        assert_eq!(display_number(2.1926554278192721e-4), "0.000219265542782");
        assert_eq!(display_number(2.58941659541707e-5), "2.58941659542e-5");
        assert_eq!(display_number(6.28e12), "6280000000000");
        assert_eq!(display_number(1e300), "1e300");
        assert_eq!(display_number(-184.0), "-184");
        assert_eq!(display_number(0.0), "0");
        assert_eq!(display_number(f64::NAN), "NaN");
    }
}
