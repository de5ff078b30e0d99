//! Careful file I/O: read an input only from a bounded regular UTF-8 file, write outputs atomically.
//!
//! The writer's rules (README, "Errors"): an output is a new file renamed over `path`; it never
//! replaces a link, a device, a directory or any file this run has read (same inode and device,
//! or same canonical path), and it replaces an existing regular file only when that file has the
//! output's own extension (`out.csv` over `out.csv`), unless `--force` is given.

use crate::error::{Result, SafeIoError};
use crate::refuse;
use std::fs::{self, File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Mutex;

/// A file this run has read: its device and inode (hard links, renamed paths) and canonical path.
struct ReadFile {
    dev_ino: Option<(u64, u64)>,
    canonical: Option<PathBuf>,
    shown: String,
}

/// Every file read in this run: no output may replace one of them.
static READ: Mutex<Vec<ReadFile>> = Mutex::new(Vec::new());

/// `--force`: an output may replace a regular file of another kind (never an input).
static FORCE: AtomicBool = AtomicBool::new(false);

/// Sets `--force` for the rest of the run.
pub fn set_force(force: bool) {
    FORCE.store(force, Ordering::Relaxed);
}

#[cfg(unix)]
fn dev_ino(meta: &fs::Metadata) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    Some((meta.dev(), meta.ino()))
}

#[cfg(not(unix))]
fn dev_ino(_: &fs::Metadata) -> Option<(u64, u64)> {
    None
}

/// Records `path` (opened, with metadata `meta`) as an input of this run.
fn note_read(path: &Path, meta: &fs::Metadata) {
    let entry = ReadFile {
        dev_ino: dev_ino(meta),
        canonical: fs::canonicalize(path).ok(),
        shown: path.display().to_string(),
    };
    if let Ok(mut read) = READ.lock() {
        read.push(entry);
    }
}

/// The input of this run that `path` is (or would be, by its canonical path), if any.
fn input_at(path: &Path) -> Option<String> {
    let read = READ.lock().ok()?;
    let meta = fs::metadata(path).ok();
    let id = meta.as_ref().and_then(dev_ino);
    // A path not there yet is compared by its canonical folder and name.
    let canonical = fs::canonicalize(path).ok().or_else(|| {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        Some(fs::canonicalize(dir).ok()?.join(path.file_name()?))
    });
    // An inode matches only while the input still holds it (a deleted input's number is reused).
    let still = |r: &ReadFile| {
        r.canonical
            .as_ref()
            .and_then(|c| fs::metadata(c).ok())
            .as_ref()
            .and_then(dev_ino)
            == r.dev_ino
    };
    read.iter()
        .find(|r| {
            (id.is_some() && r.dev_ino == id && still(r))
                || (canonical.is_some() && r.canonical == canonical)
        })
        .map(|r| r.shown.clone())
}

/// The extension of a path, lower case ("" without one).
fn extension_of(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// The largest spec file read (a spec is a few kB).
pub const MAX_SPEC_BYTES: u64 = 1 << 20;

/// What a non-regular file is, for messages.
fn kind_of(ft: &fs::FileType) -> &'static str {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if ft.is_fifo() {
            return "a FIFO";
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
    } else if ft.is_symlink() {
        "a symbolic link"
    } else if ft.is_file() {
        "a regular file"
    } else {
        "not a regular file"
    }
}

/// The largest manifest read (the default design's is about 60 kB).
pub const MAX_MANIFEST_BYTES: u64 = 16 << 20;

/// Reads a generated manifest: a regular file of at most 16 MiB, in UTF-8.
pub fn read_manifest_file(path: &Path) -> Result<String> {
    read_regular_file(path, MAX_MANIFEST_BYTES)
}

/// Reads a spec: a regular file (or a symlink resolving to one) of at most 1 MiB, in UTF-8.
pub fn read_spec_file(path: &Path) -> Result<String> {
    read_regular_file(path, MAX_SPEC_BYTES)
}

/// The largest Verilog file `verify --rtl` reads (a gate netlist of the design is a few MB).
pub const MAX_RTL_BYTES: u64 = 64 << 20;

pub fn read_rtl_file(path: &Path) -> Result<String> {
    read_regular_file(path, MAX_RTL_BYTES)
}

fn read_regular_file(path: &Path, limit: u64) -> Result<String> {
    let shown = path.display();
    let link = fs::symlink_metadata(path)
        .map_err(|e| SafeIoError::io(format!("cannot read {shown}"), e))?;
    let meta = if link.file_type().is_symlink() {
        fs::metadata(path).map_err(|e| {
            SafeIoError::io(
                format!("cannot read {shown}: the symbolic link does not resolve"),
                e,
            )
        })?
    } else {
        link
    };
    if !meta.file_type().is_file() {
        refuse!(
            "cannot read {shown}: it is {}, not a regular file",
            kind_of(&meta.file_type())
        );
    }
    // Open without blocking (a FIFO swapped in after the check would otherwise hang the open),
    // then check the opened file itself.
    let file =
        open_for_read(path).map_err(|e| SafeIoError::io(format!("cannot open {shown}"), e))?;
    let opened = file
        .metadata()
        .map_err(|e| SafeIoError::io(format!("cannot read {shown}"), e))?;
    if !opened.file_type().is_file() {
        refuse!(
            "cannot read {shown}: it is {}, not a regular file",
            kind_of(&opened.file_type())
        );
    }
    note_read(path, &opened);
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| SafeIoError::io(format!("cannot read {shown}"), e))?;
    if bytes.len() as u64 > limit {
        refuse!("cannot read {shown}: it is larger than the limit of {limit} bytes");
    }
    String::from_utf8(bytes).map_err(|e| {
        SafeIoError::Refused(format!(
            "cannot read {shown}: it is not UTF-8 text (invalid byte at offset {})",
            e.utf8_error().valid_up_to()
        ))
    })
}

#[cfg(unix)]
fn open_for_read(path: &Path) -> std::io::Result<File> {
    use std::os::unix::fs::OpenOptionsExt;
    const O_NONBLOCK: i32 = 0o4000; // Linux and most Unixes define O_NONBLOCK as 04000
    OpenOptions::new()
        .read(true)
        .custom_flags(if cfg!(target_os = "linux") {
            O_NONBLOCK
        } else {
            0
        })
        .open(path)
}

#[cfg(not(unix))]
fn open_for_read(path: &Path) -> std::io::Result<File> {
    File::open(path)
}

/// Refuses a target that is an input of this run, that exists and is not a regular file (a
/// symlink is refused as such, not followed), or that is a regular file of another kind than
/// the output (`kind`: the output's extension, e.g. "csv") without `--force`.
fn check_target(path: &Path, kind: &str) -> Result<()> {
    if let Some(input) = input_at(path) {
        refuse!(
            "refusing to write {}: it is {input}, an input of this run (no command writes over a file it reads)",
            path.display()
        );
    }
    match fs::symlink_metadata(path) {
        Ok(meta) if meta.file_type().is_file() => {
            let have = extension_of(path);
            if have != kind && !FORCE.load(Ordering::Relaxed) {
                refuse!(
                    "refusing to write {}: it exists and is not a .{kind} file (it would be replaced by one); give another name, or --force to replace it",
                    path.display()
                );
            }
            Ok(())
        }
        Ok(meta) => refuse!(
            "refusing to write {}: it is {}, not a regular file",
            path.display(),
            kind_of(&meta.file_type())
        ),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(SafeIoError::io(
            format!("cannot inspect {}", path.display()),
            e,
        )),
    }
}

static COUNTER: AtomicU64 = AtomicU64::new(0);

/// A new, uniquely named temporary file next to `path`, created with create_new.
fn create_temp_beside(path: &Path) -> Result<(PathBuf, File)> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .ok_or_else(|| {
            SafeIoError::Refused(format!(
                "refusing to write {}: no file name",
                path.display()
            ))
        })?
        .to_string_lossy()
        .into_owned();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    for _ in 0..100 {
        let k = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(format!(".{name}.tmp-{}-{nanos}-{k}", std::process::id()));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => return Ok((tmp, f)),
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => {
                return Err(SafeIoError::io(
                    format!("cannot create a temporary file in {}", dir.display()),
                    e,
                ))
            }
        }
    }
    refuse!(
        "cannot create a temporary file in {}: 100 names taken",
        dir.display()
    )
}

/// Creates the folder `path` goes into; refuses a folder that is a symbolic link.
fn ensure_parent(path: &Path) -> Result<()> {
    let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) else {
        return Ok(());
    };
    fs::create_dir_all(dir)
        .map_err(|e| SafeIoError::io(format!("cannot create {}", dir.display()), e))?;
    let meta = fs::symlink_metadata(dir)
        .map_err(|e| SafeIoError::io(format!("cannot inspect {}", dir.display()), e))?;
    if !meta.file_type().is_dir() {
        refuse!(
            "refusing to write into {}: it is {}, not a directory",
            dir.display(),
            kind_of(&meta.file_type())
        );
    }
    Ok(())
}

/// Writes `bytes` to a new temporary file beside `path` and fsyncs it; the caller renames it.
fn stage(path: &Path, kind: &str, bytes: &[u8]) -> Result<PathBuf> {
    check_target(path, kind)?;
    ensure_parent(path)?;
    let (tmp, mut file) = create_temp_beside(path)?;
    let written = file
        .write_all(bytes)
        .and_then(|_| file.flush())
        .and_then(|_| file.sync_all());
    drop(file);
    if let Err(e) = written {
        let _ = fs::remove_file(&tmp);
        return Err(SafeIoError::io(
            format!(
                "cannot write {} (temporary {})",
                path.display(),
                tmp.display()
            ),
            e,
        ));
    }
    Ok(tmp)
}

/// Renames a staged temporary over `path`, checking again that the target is not a non-regular file.
fn commit(tmp: &Path, path: &Path, kind: &str) -> Result<()> {
    check_target(path, kind)?;
    fs::rename(tmp, path)
        .map_err(|e| SafeIoError::io(format!("cannot rename into {}", path.display()), e))?;
    // Make the rename itself durable (best effort: not every file system syncs a directory).
    if let Some(dir) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
    Ok(())
}

/// Writes `bytes`, an output of kind `kind` (its extension: "csv", "svg", "json"), to `path`
/// atomically: a temporary in the same directory, fsync, rename. Refuses a `path` that exists
/// and is not a regular file (symlink, device, FIFO, directory), an input of this run, or a
/// regular file with another extension than `kind` (unless `--force`).
pub fn write_file_atomic(path: &Path, kind: &str, bytes: &[u8]) -> Result<()> {
    let tmp = stage(path, kind, bytes)?;
    commit(&tmp, path, kind).inspect_err(|_| {
        let _ = fs::remove_file(&tmp);
    })
}

/// Writes every `(name, bytes)` into `dir`: all are staged (written and fsynced) first, then all
/// are renamed. On any failure the remaining temporaries are removed.
pub fn write_files_atomic(dir: &Path, files: &[(String, Vec<u8>)]) -> Result<()> {
    let mut staged: Vec<(PathBuf, PathBuf)> = Vec::with_capacity(files.len());
    let cleanup = |staged: &[(PathBuf, PathBuf)]| {
        for (tmp, _) in staged {
            let _ = fs::remove_file(tmp);
        }
    };
    for (name, bytes) in files {
        let p = Path::new(name);
        if p.is_absolute()
            || p.components()
                .any(|c| !matches!(c, std::path::Component::Normal(_)))
        {
            cleanup(&staged);
            refuse!(
                "refusing to write {name:?}: not a plain name inside {}",
                dir.display()
            );
        }
        let path = dir.join(p);
        match stage(&path, &extension_of(&path), bytes) {
            Ok(tmp) => staged.push((tmp, path)),
            Err(e) => {
                cleanup(&staged);
                return Err(e);
            }
        }
    }
    for (k, (tmp, path)) in staged.iter().enumerate() {
        if let Err(e) = commit(tmp, path, &extension_of(path)) {
            cleanup(&staged[k..]);
            return Err(e);
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The error and its sources joined by ": ", as the command line prints them.
    fn chain(e: &SafeIoError) -> String {
        let mut text = e.to_string();
        let mut at: Option<&dyn std::error::Error> = std::error::Error::source(e);
        while let Some(s) = at {
            text.push_str(&format!(": {s}"));
            at = s.source();
        }
        text
    }

    /// A fresh directory under the system temp dir, removed on drop.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(tag: &str) -> TempDir {
            let k = COUNTER.fetch_add(1, Ordering::Relaxed);
            let p =
                std::env::temp_dir().join(format!("avc-safe-io-{tag}-{}-{k}", std::process::id()));
            let _ = fs::remove_dir_all(&p);
            fs::create_dir_all(&p).unwrap();
            TempDir(p)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = fs::remove_dir_all(&self.0);
        }
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn reads_a_regular_file_and_a_symlink_to_one() {
        let t = TempDir::new("read");
        let f = t.0.join("spec.toml");
        fs::write(&f, "name = \"x\"\n").unwrap();
        assert_eq!(read_spec_file(&f).unwrap(), "name = \"x\"\n");
        #[cfg(unix)]
        {
            let l = t.0.join("link.toml");
            std::os::unix::fs::symlink(&f, &l).unwrap();
            assert_eq!(read_spec_file(&l).unwrap(), "name = \"x\"\n");
        }
    }

    #[test]
    fn refuses_a_directory_a_device_and_a_dangling_link() {
        let t = TempDir::new("notfile");
        let e = read_spec_file(&t.0).unwrap_err().to_string();
        assert!(e.ends_with("it is a directory, not a regular file"), "{e}");
        let e = read_spec_file(Path::new("/dev/null"))
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "cannot read /dev/null: it is a character device, not a regular file"
        );
        #[cfg(unix)]
        {
            let l = t.0.join("dangling.toml");
            std::os::unix::fs::symlink(t.0.join("missing"), &l).unwrap();
            let e = chain(&read_spec_file(&l).unwrap_err());
            assert!(e.contains("the symbolic link does not resolve"), "{e}");
        }
    }

    #[test]
    fn refuses_a_fifo_without_blocking() {
        let t = TempDir::new("fifo");
        let f = t.0.join("spec.toml");
        let ok = std::process::Command::new("mkfifo")
            .arg(&f)
            .status()
            .map(|s| s.success())
            .unwrap_or(false);
        if !ok {
            eprintln!("mkfifo unavailable: skipped");
            return;
        }
        let e = read_spec_file(&f).unwrap_err().to_string();
        assert!(e.ends_with("it is a FIFO, not a regular file"), "{e}");
    }

    #[test]
    fn refuses_an_oversized_file_and_non_utf8() {
        let t = TempDir::new("size");
        let big = t.0.join("big.toml");
        fs::write(&big, vec![b'#'; MAX_SPEC_BYTES as usize + 1]).unwrap();
        let e = read_spec_file(&big).unwrap_err().to_string();
        assert!(
            e.ends_with("it is larger than the limit of 1048576 bytes"),
            "{e}"
        );
        let exact = t.0.join("exact.toml");
        fs::write(&exact, vec![b'#'; MAX_SPEC_BYTES as usize]).unwrap();
        assert_eq!(read_spec_file(&exact).unwrap().len(), 1 << 20);
        let bad = t.0.join("bad.toml");
        fs::write(&bad, b"name = \"\xff\"").unwrap();
        let e = read_spec_file(&bad).unwrap_err().to_string();
        assert!(
            e.ends_with("it is not UTF-8 text (invalid byte at offset 8)"),
            "{e}"
        );
    }

    #[test]
    fn writes_atomically_and_replaces_a_regular_file() {
        let t = TempDir::new("write");
        let f = t.0.join("out.v");
        write_file_atomic(&f, "v", b"one").unwrap();
        write_file_atomic(&f, "v", b"two").unwrap();
        assert_eq!(fs::read(&f).unwrap(), b"two");
        assert_eq!(entries(&t.0), vec!["out.v"], "no temporaries left");
    }

    #[test]
    fn refuses_a_symlink_target_and_leaves_what_it_points_to() {
        let t = TempDir::new("symlink");
        let victim = t.0.join("victim");
        fs::write(&victim, b"keep").unwrap();
        #[cfg(unix)]
        {
            let l = t.0.join("out.v");
            std::os::unix::fs::symlink(&victim, &l).unwrap();
            let e = write_file_atomic(&l, "v", b"evil").unwrap_err().to_string();
            assert!(
                e.ends_with("it is a symbolic link, not a regular file"),
                "{e}"
            );
            assert_eq!(fs::read(&victim).unwrap(), b"keep");
            assert_eq!(entries(&t.0), vec!["out.v", "victim"]);
        }
    }

    #[test]
    fn refuses_devices_and_directories_as_targets() {
        let e = write_file_atomic(Path::new("/dev/null"), "v", b"x")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "refusing to write /dev/null: it is a character device, not a regular file"
        );
        let e = write_file_atomic(Path::new("/dev/full"), "v", b"x")
            .unwrap_err()
            .to_string();
        assert_eq!(
            e,
            "refusing to write /dev/full: it is a character device, not a regular file"
        );
        let t = TempDir::new("dir");
        let d = t.0.join("sub");
        fs::create_dir(&d).unwrap();
        let e = write_file_atomic(&d, "v", b"x").unwrap_err().to_string();
        assert!(e.ends_with("it is a directory, not a regular file"), "{e}");
    }

    #[test]
    fn a_write_error_is_reported() {
        // A folder that cannot be made (a regular file is in the way): reported, nothing written.
        let t = TempDir::new("missing");
        fs::write(t.0.join("file"), b"").unwrap();
        let e = chain(&write_file_atomic(&t.0.join("file/sub/out.v"), "v", b"x").unwrap_err());
        assert!(e.starts_with("cannot"), "{e}");
    }

    #[test]
    fn many_files_stage_then_rename_and_clean_up_on_failure() {
        let t = TempDir::new("many");
        let files = vec![
            ("a.v".to_string(), b"a".to_vec()),
            ("b.json".to_string(), b"b".to_vec()),
        ];
        write_files_atomic(&t.0, &files).unwrap();
        assert_eq!(entries(&t.0), vec!["a.v", "b.json"]);
        // The second target is a directory: nothing is renamed, no temporary is left.
        fs::create_dir(t.0.join("c.v")).unwrap();
        let bad = vec![
            ("a.v".to_string(), b"new".to_vec()),
            ("c.v".to_string(), b"c".to_vec()),
        ];
        let e = write_files_atomic(&t.0, &bad).unwrap_err().to_string();
        assert!(e.ends_with("it is a directory, not a regular file"), "{e}");
        assert_eq!(fs::read(t.0.join("a.v")).unwrap(), b"a");
        assert_eq!(entries(&t.0), vec!["a.v", "b.json", "c.v"]);
        let e = write_files_atomic(&t.0, &[("../x".to_string(), vec![])])
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("refusing to write \"../x\""), "{e}");
    }

    #[test]
    fn never_writes_over_an_input_or_a_file_of_another_kind() {
        let t = TempDir::new("inputs");
        let spec = t.0.join("spec.toml");
        fs::write(&spec, "name = \"x\"\n").unwrap();
        read_spec_file(&spec).unwrap();
        // The input itself, by any name: its path, a hard link, a path through "..".
        let e = write_file_atomic(&spec, "toml", b"k\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("an input of this run"), "{e}");
        let hard = t.0.join("hard.csv");
        fs::hard_link(&spec, &hard).unwrap();
        let e = write_file_atomic(&hard, "csv", b"k\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("an input of this run"), "{e}");
        let dotted = t.0.join("sub/../spec.toml");
        fs::create_dir(t.0.join("sub")).unwrap();
        let e = write_file_atomic(&dotted, "toml", b"k\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("an input of this run"), "{e}");
        // --force does not lift the input rule.
        set_force(true);
        let e = write_file_atomic(&spec, "csv", b"k\n")
            .unwrap_err()
            .to_string();
        set_force(false);
        assert!(e.contains("an input of this run"), "{e}");
        assert_eq!(fs::read(&spec).unwrap(), b"name = \"x\"\n");
        // Another file of another kind: refused without --force, named.
        let notes = t.0.join("notes.txt");
        fs::write(&notes, "mine").unwrap();
        let e = write_file_atomic(&notes, "csv", b"k\n")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("is not a .csv file") && e.contains("--force"),
            "{e}"
        );
        assert_eq!(fs::read(&notes).unwrap(), b"mine");
        // A new file may have any name; a file of the output's kind is replaced.
        write_file_atomic(&t.0.join("trace.txt"), "csv", b"k\n").unwrap();
        let csv = t.0.join("trace.csv");
        fs::write(&csv, "old").unwrap();
        write_file_atomic(&csv, "csv", b"k\n").unwrap();
        assert_eq!(fs::read(&csv).unwrap(), b"k\n");
    }
}
