//! The one way every subcommand writes a file: the path is checked before any work is done
//! (extension, folder created and writable, not one of the command's inputs nor another of
//! its outputs), and the content goes to a temporary file beside it that is renamed into place
//! only once complete, so a failure never leaves a half-written or emptied file, and no
//! command can write over what it read.

use std::path::{Path, PathBuf};

/// The files a command reads and the outputs it has planned so far.
#[derive(Debug, Default)]
pub struct Outputs {
    inputs: Vec<(String, PathBuf)>,
    planned: Vec<PathBuf>,
}

/// One planned output file; dropping it without [`OutputFile::commit`] leaves the destination
/// as it was and removes the temporary.
#[derive(Debug)]
pub struct OutputFile {
    flag: String,
    path: PathBuf,
    tmp: PathBuf,
    /// The destination is a FIFO, device or the like (`/dev/stdout`): written directly.
    direct: bool,
    committed: bool,
}

/// True when `a` and `b` name the same existing file (after symlinks; hard links too on Unix).
fn same_file(a: &Path, b: &Path) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// `path` with its folder made absolute and symlinks resolved (the file itself need not
/// exist), to compare planned outputs with each other.
fn resolved(path: &Path) -> PathBuf {
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    let base = match parent {
        Some(p) => p.canonicalize().unwrap_or_else(|_| p.to_path_buf()),
        None => std::env::current_dir().unwrap_or_default(),
    };
    match path.file_name() {
        Some(n) => base.join(n),
        None => base,
    }
}

impl Outputs {
    /// Remembers an input (`what` names it in messages, e.g. "avatar"); missing paths are
    /// skipped (their own read reports them).
    pub fn input(&mut self, what: &str, path: &Path) -> &mut Self {
        self.inputs.push((what.to_string(), path.to_path_buf()));
        self
    }

    /// Checks the output `path` given by `flag` before the work: one of `extensions`
    /// (lowercase, without the dot; empty: any), not a folder, not an input, not planned
    /// twice; creates its folder (and the folders above it) and proves it writable.
    pub fn plan(
        &mut self,
        flag: &str,
        path: &Path,
        extensions: &[&str],
    ) -> anyhow::Result<OutputFile> {
        let shown = path.display();
        if path.as_os_str().is_empty() || path.file_name().is_none() {
            anyhow::bail!("{flag} {shown}: not a file name");
        }
        if !extensions.is_empty() {
            let ext = path
                .extension()
                .and_then(|e| e.to_str())
                .map(str::to_ascii_lowercase)
                .unwrap_or_default();
            if !extensions.contains(&ext.as_str()) {
                let list: Vec<String> = extensions.iter().map(|e| format!(".{e}")).collect();
                anyhow::bail!(
                    "{flag} {shown}: cannot write .{ext} here; use a {} file name",
                    list.join(" or ")
                );
            }
        }
        for (what, input) in &self.inputs {
            if same_file(path, input) {
                anyhow::bail!(
                    "{flag} {shown} is the {what} this command reads ({}); it would be overwritten, choose another output name",
                    input.display()
                );
            }
        }
        let key = resolved(path);
        if self.planned.contains(&key) {
            anyhow::bail!("{flag} {shown}: another output of this command is written there too");
        }
        let direct = match std::fs::metadata(path) {
            Ok(m) if m.is_dir() => anyhow::bail!("{flag} {shown} is a folder, not a file name"),
            Ok(m) => !m.is_file(),
            Err(_) => false,
        };
        let folder = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        if !direct {
            if folder.exists() && !folder.is_dir() {
                anyhow::bail!(
                    "{flag} {shown}: {} is a file, not a folder",
                    folder.display()
                );
            }
            std::fs::create_dir_all(folder).map_err(|e| {
                anyhow::anyhow!(
                    "{flag} {shown}: cannot create folder {}: {e}",
                    folder.display()
                )
            })?;
        }
        let tmp = if direct {
            path.to_path_buf()
        } else {
            tryon::write::temp_path(path)
        };
        if !direct {
            // prove the folder writable now, not after the work
            std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&tmp)
                .and_then(|_| std::fs::remove_file(&tmp))
                .map_err(|e| {
                    anyhow::anyhow!(
                        "{flag} {shown}: cannot write in folder {}: {e}",
                        folder.display()
                    )
                })?;
        }
        self.planned.push(key);
        Ok(OutputFile {
            flag: flag.to_string(),
            path: path.to_path_buf(),
            tmp,
            direct,
            committed: false,
        })
    }
}

impl OutputFile {
    /// The destination.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Writes the content with `write`, given the temporary path (same folder and extension
    /// as the destination), then renames it into place.
    pub fn write_with(
        mut self,
        write: impl FnOnce(&Path) -> anyhow::Result<()>,
    ) -> anyhow::Result<()> {
        write(&self.tmp)
            .map_err(|e| anyhow::anyhow!("{} {}: {e:#}", self.flag, self.path.display()))?;
        if !self.direct {
            std::fs::rename(&self.tmp, &self.path).map_err(|e| {
                anyhow::anyhow!(
                    "{} {}: cannot move the finished file into place: {e}",
                    self.flag,
                    self.path.display()
                )
            })?;
        }
        self.committed = true;
        Ok(())
    }

    /// Writes `bytes` (see [`OutputFile::write_with`]).
    pub fn write(self, bytes: &[u8]) -> anyhow::Result<()> {
        self.write_with(|tmp| std::fs::write(tmp, bytes).map_err(anyhow::Error::from))
    }
}

impl Drop for OutputFile {
    fn drop(&mut self) {
        if !self.committed && !self.direct {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("tryon-out-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        d
    }

    #[test]
    fn an_input_is_never_an_output() {
        let d = tmp("input");
        let input = d.join("x.json");
        std::fs::write(&input, "{}").expect("write");
        let mut o = Outputs::default();
        o.input("pattern", &input);
        let e = o.plan("--out", &input, &["json"]).expect_err("input");
        assert!(e.to_string().contains("pattern"), "{e}");
        // through a different spelling of the same path
        let e = o
            .plan("--out", &d.join(".").join("x.json"), &[])
            .expect_err("input");
        assert!(e.to_string().contains("overwritten"), "{e}");
        assert_eq!(std::fs::read_to_string(&input).expect("read"), "{}");
    }

    #[test]
    fn a_failed_write_leaves_the_old_file_and_no_temporary() {
        let d = tmp("fail");
        let out = d.join("shot.png");
        std::fs::write(&out, "old").expect("write");
        let f = Outputs::default()
            .plan("--screenshot", &out, &["png"])
            .expect("plan");
        let e = f
            .write_with(|t| {
                std::fs::write(t, "half")?;
                anyhow::bail!("renderer failed")
            })
            .expect_err("fails");
        assert!(e.to_string().contains("renderer failed"), "{e}");
        assert_eq!(std::fs::read_to_string(&out).expect("read"), "old");
        let left: Vec<_> = std::fs::read_dir(&d).expect("dir").collect();
        assert_eq!(left.len(), 1, "{left:?}");
        let f = Outputs::default()
            .plan("--screenshot", &out, &["png"])
            .expect("plan");
        f.write(b"new").expect("write");
        assert_eq!(std::fs::read_to_string(&out).expect("read"), "new");
    }

    #[test]
    fn folders_are_created_and_bad_names_refused_before_work() {
        let d = tmp("plan");
        let mut o = Outputs::default();
        let deep = d.join("a/b/r.json");
        o.plan("--report", &deep, &["json"]).expect("plan");
        assert!(d.join("a/b").is_dir());
        assert!(o.plan("--export", &deep, &[]).is_err(), "planned twice");
        assert!(o.plan("--screenshot", &d.join("s.jpg"), &["png"]).is_err());
        assert!(o.plan("--report", &d, &[]).is_err(), "a folder");
        std::fs::write(d.join("file"), "").expect("write");
        let e = o
            .plan("--report", &d.join("file/r.json"), &[])
            .expect_err("under a file");
        assert!(e.to_string().contains("not a folder"), "{e}");
    }
}
