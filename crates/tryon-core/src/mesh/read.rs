//! The one way tryon reads an input file (avatar, glTF buffer, pattern, parameters, settings):
//! only regular files, never blocking on a FIFO or device, and never more bytes than the
//! format's cap, so that `/dev/zero`, a FIFO or a symlink to either is a clear error instead of
//! a hang or runaway memory. Also the rule for the files a glTF model may reference.

use std::io::Read;
use std::path::{Component, Path, PathBuf};

/// What is being read: its name in messages and the most bytes a read may take.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InputKind {
    /// Used in messages, e.g. "avatar" or "parameters file".
    pub what: &'static str,
    /// Largest accepted file, bytes.
    pub limit_bytes: u64,
}

/// An avatar mesh file (GLB / glTF / OBJ): the largest scanned bodies are tens of MB.
pub const AVATAR: InputKind = InputKind {
    what: "avatar",
    limit_bytes: 512 << 20,
};
/// A buffer or file referenced by a glTF model.
pub const GLTF_BUFFER: InputKind = InputKind {
    what: "glTF buffer",
    limit_bytes: 512 << 20,
};
/// A sewing pattern JSON (real patterns are tens of KB).
pub const PATTERN: InputKind = InputKind {
    what: "pattern",
    limit_bytes: 16 << 20,
};
/// A `--params` file (a parameter object or a whole drape report).
pub const PARAMS: InputKind = InputKind {
    what: "parameters file",
    limit_bytes: 4 << 20,
};
/// A scene file saved by the viewer (`tryon drape --scene`).
pub const SCENE: InputKind = InputKind {
    what: "scene file",
    limit_bytes: 4 << 20,
};
/// The viewer's `settings.json`.
pub const SETTINGS: InputKind = InputKind {
    what: "settings file",
    limit_bytes: 1 << 20,
};

/// Why an input could not be read. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// Nothing at that path.
    #[error("{}: file not found; check the path", .path.display())]
    NotFound {
        /// The path asked for.
        path: PathBuf,
    },
    /// A directory, FIFO, socket or device: only regular files are read.
    #[error("{}: the {what} is {kind}, not a regular file; tryon reads only regular files", .path.display())]
    NotAFile {
        /// The path asked for.
        path: PathBuf,
        /// "avatar", "pattern", ...
        what: &'static str,
        /// "a directory", "a FIFO (named pipe)", "a character device", ...
        kind: &'static str,
    },
    /// Larger than the format's cap.
    #[error("{}: the {what} is larger than the {} MiB limit for this kind of file ({size} bytes or more)", .path.display(), .limit_bytes >> 20)]
    TooLarge {
        /// The path asked for.
        path: PathBuf,
        /// "avatar", "pattern", ...
        what: &'static str,
        /// The cap, bytes.
        limit_bytes: u64,
        /// Bytes found (at least).
        size: u64,
    },
    /// Permissions or another I/O failure.
    #[error("{}: cannot read the {what}: {source}", .path.display())]
    Io {
        /// The path asked for.
        path: PathBuf,
        /// "avatar", "pattern", ...
        what: &'static str,
        /// The underlying error.
        source: std::io::Error,
    },
}

/// What a non-regular file is, for messages.
fn file_kind(ft: std::fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO (named pipe)";
        }
        if ft.is_char_device() {
            return "a character device";
        }
        if ft.is_block_device() {
            return "a block device";
        }
        if ft.is_socket() {
            return "a socket";
        }
    }
    if ft.is_dir() {
        "a directory"
    } else {
        "not a regular file"
    }
}

/// Reads the whole of `path` as `kind`: the path (after symlinks) must be a regular file of at
/// most `kind.limit_bytes`. The type is checked before the file is opened, so a FIFO never
/// blocks, and the read itself stops one byte past the cap, so a file growing meanwhile
/// cannot take more.
pub fn read_input(path: &Path, kind: InputKind) -> Result<Vec<u8>, ReadError> {
    let io = |source: std::io::Error| ReadError::Io {
        path: path.into(),
        what: kind.what,
        source,
    };
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(ReadError::NotFound { path: path.into() })
        }
        Err(e) => return Err(io(e)),
    };
    let not_a_file = |ft| ReadError::NotAFile {
        path: path.into(),
        what: kind.what,
        kind: file_kind(ft),
    };
    if !meta.is_file() {
        return Err(not_a_file(meta.file_type()));
    }
    let too_large = |size| ReadError::TooLarge {
        path: path.into(),
        what: kind.what,
        limit_bytes: kind.limit_bytes,
        size,
    };
    if meta.len() > kind.limit_bytes {
        return Err(too_large(meta.len()));
    }
    let file = std::fs::File::open(path).map_err(io)?;
    // the path may have been swapped between the check and the open: check what was opened
    let opened = file.metadata().map_err(io)?;
    if !opened.is_file() {
        return Err(not_a_file(opened.file_type()));
    }
    let mut bytes = Vec::with_capacity(opened.len().min(kind.limit_bytes) as usize + 1);
    file.take(kind.limit_bytes + 1)
        .read_to_end(&mut bytes)
        .map_err(io)?;
    if bytes.len() as u64 > kind.limit_bytes {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// [`read_input`] as UTF-8 text; invalid UTF-8 is an I/O error of kind `InvalidData`.
pub fn read_input_text(path: &Path, kind: InputKind) -> Result<String, ReadError> {
    let bytes = read_input(path, kind)?;
    String::from_utf8(bytes).map_err(|e| ReadError::Io {
        path: path.into(),
        what: kind.what,
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        ),
    })
}

/// Decodes `%XX` escapes of a URI path (glTF URIs are URI references); None when the escapes
/// are malformed or the result is not UTF-8.
fn percent_decode(uri: &str) -> Option<String> {
    let b = uri.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// Where the file referenced by `uri` from a model in `folder` lies, if the reference is
/// allowed: a relative path (percent-escapes decoded) that stays inside `folder`, also after
/// symlinks. Absolute paths, any URI scheme (`file:`, `http:`, a drive letter), and `..`
/// that climbs out of the folder are refused with the reason. `data:` URIs are not files and
/// are handled by the caller.
pub fn model_relative_file(folder: &Path, uri: &str) -> Result<PathBuf, String> {
    if let Some((scheme, _)) = uri.split_once(':') {
        if !scheme.contains('/') {
            return Err(format!(
                "has the URI scheme '{scheme}:'; a model may only reference files beside it by a relative path"
            ));
        }
    }
    let decoded = percent_decode(uri).ok_or("has a malformed %-escape or is not UTF-8")?;
    if decoded.is_empty() {
        return Err("is empty".into());
    }
    let rel = Path::new(&decoded);
    if decoded.starts_with('/') || decoded.starts_with('\\') || rel.is_absolute() {
        return Err(
            "is an absolute path; a model may only reference files beside it by a relative path"
                .into(),
        );
    }
    let mut depth = 0usize;
    for c in rel.components() {
        match c {
            Component::Normal(_) => depth += 1,
            Component::CurDir => {}
            Component::ParentDir => {
                depth = depth.checked_sub(1).ok_or(
                    "climbs out of the model's folder with '..'; a model may only reference files inside its folder",
                )?;
            }
            Component::RootDir | Component::Prefix(_) => {
                return Err("is an absolute path".into());
            }
        }
    }
    let joined = folder.join(rel);
    // symlinks inside the folder must not lead out of it either
    if let (Ok(base), Ok(target)) = (folder.canonicalize(), joined.canonicalize()) {
        if !target.starts_with(&base) {
            return Err(format!(
                "leads out of the model's folder (to {}) through a symbolic link",
                target.display()
            ));
        }
    }
    Ok(joined)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("tryon-read-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).expect("temp dir");
        d
    }

    #[test]
    fn regular_files_are_read_and_capped() {
        let d = tmp("cap");
        let p = d.join("a.json");
        std::fs::write(&p, b"0123456789").expect("write");
        let small = InputKind {
            what: "test file",
            limit_bytes: 10,
        };
        assert_eq!(read_input(&p, small).expect("read"), b"0123456789");
        let tiny = InputKind {
            limit_bytes: 9,
            ..small
        };
        let e = read_input(&p, tiny).expect_err("over the cap");
        assert!(matches!(e, ReadError::TooLarge { .. }), "{e}");
        assert!(e.to_string().contains("limit"), "{e}");
        assert!(matches!(
            read_input(&d.join("missing"), small),
            Err(ReadError::NotFound { .. })
        ));
        let e = read_input(&d, small).expect_err("a directory");
        assert!(e.to_string().contains("a directory"), "{e}");
    }

    #[cfg(unix)]
    #[test]
    fn devices_and_symlinks_to_them_are_refused_without_reading() {
        let d = tmp("dev");
        let link = d.join("zero.glb");
        let _ = std::fs::remove_file(&link);
        std::os::unix::fs::symlink("/dev/zero", &link).expect("symlink");
        for p in [Path::new("/dev/zero"), link.as_path()] {
            let e = read_input(p, AVATAR).expect_err("device");
            assert!(e.to_string().contains("character device"), "{e}");
        }
    }

    #[test]
    fn model_references_stay_in_the_folder() {
        let d = tmp("uri");
        std::fs::create_dir_all(d.join("sub")).expect("sub");
        assert_eq!(
            model_relative_file(&d, "sub/../a%20b.bin").expect("inside"),
            d.join("sub/../a b.bin")
        );
        for bad in [
            "/etc/passwd",
            "file:///etc/passwd",
            "file:a.bin",
            "http://example.com/a.bin",
            "../a.bin",
            "sub/../../a.bin",
            "C:/x.bin",
            "%2e%2e/a.bin",
            "%zz",
        ] {
            assert!(model_relative_file(&d, bad).is_err(), "{bad} accepted");
        }
    }
}
