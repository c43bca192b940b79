//! Files written atomically (a temporary file flushed to disk, then renamed over), and
//! JSON and TOML records read back naming the file in their errors: run directories,
//! recordings and reports use them.

use std::io::Write;
use std::path::Path;

use anyhow::Context;

/// What `write_atomic` and `resume::write` name their files and folders while they are
/// written.
pub const PARTIAL_SUFFIX: &str = ".partial";

/// Writes `bytes` to `path` so that readers see the old file or the new one, never a
/// part: a temporary file in the same folder, flushed to disk, then renamed over.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let folder = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().context("a file name")?.to_string_lossy();
    let temporary = folder.join(format!(".{name}{PARTIAL_SUFFIX}"));
    write_synced(&temporary, bytes)?;
    std::fs::rename(&temporary, path)
        .with_context(|| format!("cannot replace {}", path.display()))?;
    sync_folder(folder);
    Ok(())
}

/// A JSON file read whole, its path named in the error.
pub fn read_json<T: for<'de> serde::Deserialize<'de>>(path: &Path) -> anyhow::Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: malformed", path.display()))
}

/// A TOML file read whole, `None` if there is none; `what` names it in the error.
pub fn read_toml_if_present<T: for<'de> serde::Deserialize<'de>>(
    path: &Path,
    what: &str,
) -> anyhow::Result<Option<T>> {
    if !path.exists() {
        return Ok(None);
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let value =
        toml::from_str(&text).with_context(|| format!("{}: malformed {what}", path.display()))?;
    Ok(Some(value))
}

/// Writes `bytes` to a new file at `path` and flushes it to disk.
pub(crate) fn write_synced(path: &Path, bytes: &[u8]) -> anyhow::Result<()> {
    let cannot = || format!("cannot write {}", path.display());
    let mut file = std::fs::File::create(path).with_context(cannot)?;
    file.write_all(bytes)
        .and_then(|()| file.sync_all())
        .with_context(cannot)
}

/// Persists the renames in `folder`.
pub(crate) fn sync_folder(folder: &Path) {
    if let Ok(dir) = std::fs::File::open(folder) {
        // Not every filesystem can sync a folder; the rename is atomic regardless.
        let _ = dir.sync_all();
    }
}
