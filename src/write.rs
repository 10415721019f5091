//! The one rule for where a tool writes a file before it is complete: a temporary beside the
//! destination (same folder, so the rename is atomic; the extension kept last, so writers that
//! pick the format by it still see it), renamed into place when the content is whole. The CLI's
//! `OutputFile` and the benchmark's and `tryon perf`'s result files use it.

use std::path::{Path, PathBuf};

/// The temporary beside `path` that its content is written to first.
pub fn temp_path(path: &Path) -> PathBuf {
    let folder = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    folder.join(format!(".{name}.{}.tmp{ext}", std::process::id()))
}

/// Writes `path` through [`temp_path`]: `write` fills the temporary, which is then renamed
/// into place; on failure the temporary is removed and an existing file is left as it was.
pub fn write_via_temp(
    path: &Path,
    write: impl FnOnce(&Path) -> anyhow::Result<()>,
) -> anyhow::Result<()> {
    let tmp = temp_path(path);
    let done = write(&tmp).and_then(|()| {
        std::fs::rename(&tmp, path)
            .map_err(|e| anyhow::anyhow!("cannot move the finished file into place: {e}"))
    });
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done.map_err(|e| anyhow::anyhow!("cannot write {}: {e:#}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let d = std::env::temp_dir().join(format!("tryon-write-{}", std::process::id()));
        std::fs::create_dir_all(&d).expect("temp dir");
        let out = d.join("results.csv");
        std::fs::write(&out, "old").expect("write");
        let e = write_via_temp(&out, |tmp| {
            std::fs::write(tmp, "half")?;
            anyhow::bail!("interrupted")
        });
        assert!(e.is_err());
        assert_eq!(std::fs::read_to_string(&out).expect("read"), "old");
        assert!(!temp_path(&out).exists());
        write_via_temp(&out, |tmp| Ok(std::fs::write(tmp, "new")?)).expect("write");
        assert_eq!(std::fs::read_to_string(&out).expect("read"), "new");
        let _ = std::fs::remove_dir_all(&d);
    }
}
