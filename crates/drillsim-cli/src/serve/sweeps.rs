//! Precomputed sweep folders (`drillsim sweep --plot`) under `--sweeps DIR`, shown as their
//! maps. Only what a listing of DIR finds is served: a folder with a results.csv, and its
//! PNG pictures; a name in a request is looked up in that listing, never joined to a path.

use std::path::{Path, PathBuf};

/// A picture larger than this is not served (bytes).
const MAX_PICTURE: u64 = 32 * 1024 * 1024;

/// A sweep folder: its name (DIR's own folder name for DIR itself), its cases and maps.
pub struct Sweep {
    pub name: String,
    pub path: PathBuf,
    pub cases: usize,
    pub maps: Vec<String>,
}

/// The sweep folders of `dir`: itself and its subfolders (one level), sorted by name.
pub fn list(dir: &Path) -> Vec<Sweep> {
    let own = std::fs::canonicalize(dir)
        .ok()
        .and_then(|d| d.file_name().map(|n| n.to_string_lossy().to_string()))
        .filter(|n| safe(n))
        .unwrap_or_else(|| "sweep".into());
    let mut folders = vec![(own, dir.to_path_buf())];
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if e.path().is_dir() && safe(&name) {
                folders.push((name, e.path()));
            }
        }
    }
    let mut sweeps: Vec<Sweep> = folders
        .into_iter()
        .filter_map(|(name, path)| {
            let results = std::fs::read_to_string(path.join("results.csv")).ok()?;
            let mut maps: Vec<String> = std::fs::read_dir(&path)
                .ok()?
                .flatten()
                .map(|e| e.file_name().to_string_lossy().to_string())
                .filter(|n| n.ends_with(".png") && safe(n))
                .collect();
            maps.sort();
            Some(Sweep {
                name,
                path,
                cases: results.lines().count().saturating_sub(1),
                maps,
            })
        })
        .collect();
    sweeps.sort_by(|a, b| a.name.cmp(&b.name));
    sweeps
}

/// A picture of a listed sweep, by the names the listing gave.
pub fn picture(dir: &Path, sweep: &str, file: &str) -> Result<Vec<u8>, String> {
    let all = list(dir);
    let s = all
        .iter()
        .find(|s| s.name == sweep)
        .ok_or_else(|| format!("no sweep folder '{sweep}'"))?;
    if !s.maps.iter().any(|m| m == file) {
        return Err(format!("sweep '{sweep}' has no picture '{file}'"));
    }
    let path = s.path.join(file);
    let size = std::fs::metadata(&path).map_err(|e| e.to_string())?.len();
    if size > MAX_PICTURE {
        return Err(format!(
            "{file} is {size} bytes, over the {MAX_PICTURE} served"
        ));
    }
    std::fs::read(&path).map_err(|e| format!("{file}: {e}"))
}

/// Letters, digits, `-`, `_` and `.` (not leading): a name that needs no escaping.
fn safe(name: &str) -> bool {
    !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))
}
