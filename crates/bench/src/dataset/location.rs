//! Where the shipped dataset (`data/point`) is found, by the CLI, by an
//! installed binary and by the Python wheel, from any working directory.
//!
//! The order, first match wins:
//! 1. the `--data DIR` flag (or the wheel's `data=` argument), as given;
//! 2. the `POINT_DATA` environment variable, as given;
//! 3. package data: the copy installed with the wheel (the wheel passes
//!    its package folder), or `share/point/data/point` beside an installed
//!    `bin/point-bench`;
//! 4. the repository: `data/point` in the working directory or any folder
//!    above it, then the checkout this binary was built from.
//!
//! Candidates 3 and 4 count only when they hold a dataset (an
//! `instructions.jsonl`); 1 and 2 are taken as given, so that
//! `dataset regenerate` can write a fresh directory and a mistyped path is
//! reported where it is read.

use super::DatasetError;
use std::path::{Path, PathBuf};

/// The environment variable naming the dataset directory.
pub const DATA_ENV: &str = "POINT_DATA";

/// The dataset's folder inside a repository.
const REPO_SUBDIR: &str = "data/point";

/// Which rule found the dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Found {
    /// The flag or argument.
    Flag,
    /// `$POINT_DATA`.
    Env,
    /// Installed package data.
    Package,
    /// A repository checkout.
    Repository,
}

/// Whether `dir` holds a dataset.
fn holds_dataset(dir: &Path) -> bool {
    dir.join("instructions.jsonl").is_file()
}

/// The checkout this crate was built from (it may be gone on another
/// machine: then it does not count).
fn build_checkout() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(REPO_SUBDIR)
}

/// The package-data folder beside an installed executable
/// (`PREFIX/bin/point-bench` → `PREFIX/share/point/data/point`).
fn beside_executable() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    Some(exe.parent()?.parent()?.join("share/point/data/point"))
}

/// Finds the dataset: `flag`, then `$POINT_DATA`, then `package` (the
/// wheel's package data; `None` for the CLI, which looks beside its
/// executable), then the repository. The error lists what was tried.
pub fn locate(
    flag: Option<&Path>,
    package: Option<&Path>,
) -> Result<(PathBuf, Found), DatasetError> {
    if let Some(f) = flag {
        return Ok((f.to_path_buf(), Found::Flag));
    }
    if let Some(v) = std::env::var_os(DATA_ENV).filter(|v| !v.is_empty()) {
        return Ok((PathBuf::from(v), Found::Env));
    }
    let mut tried = Vec::new();
    let packaged = match package {
        Some(p) => Some(p.to_path_buf()),
        None => beside_executable(),
    };
    if let Some(p) = packaged {
        if holds_dataset(&p) {
            return Ok((p, Found::Package));
        }
        tried.push(p);
    }
    let mut repo = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        repo.extend(cwd.ancestors().map(|a| a.join(REPO_SUBDIR)));
    }
    repo.push(build_checkout());
    for r in repo {
        if holds_dataset(&r) {
            let r = r.canonicalize().unwrap_or(r);
            return Ok((r, Found::Repository));
        }
        tried.push(r);
    }
    Err(DatasetError::NotFound {
        tried: tried
            .iter()
            .map(|p| p.display().to_string())
            .collect::<Vec<_>>()
            .join(", "),
    })
}

/// [`locate`] for the CLI and the tests: the directory only.
pub fn data_dir(flag: Option<&Path>) -> Result<PathBuf, DatasetError> {
    locate(flag, None).map(|(d, _)| d)
}

/// The dataset of the checkout this crate was built from: what the
/// repository's own tests read.
pub fn repository_data_dir() -> PathBuf {
    build_checkout()
}

#[cfg(test)]
mod tests {
    use super::*;

    // The environment is process-wide: the cases that depend on it run in
    // one test, in order.
    #[test]
    fn the_lookup_order_is_flag_env_package_repository() {
        let tmp = std::env::temp_dir().join(format!("point-locate-{}", std::process::id()));
        let pkg = tmp.join("pkg");
        std::fs::create_dir_all(&pkg).unwrap();
        let flag = tmp.join("flag");
        // SAFETY: no other test of this crate reads or writes POINT_DATA.
        unsafe { std::env::remove_var(DATA_ENV) };

        // 1. The flag wins, as given (even when it is not a dataset yet).
        assert_eq!(
            locate(Some(&flag), Some(&pkg)).unwrap(),
            (flag.clone(), Found::Flag)
        );
        // 2. An empty package folder does not count: the repository does.
        let (dir, found) = locate(None, Some(&pkg)).unwrap();
        assert_eq!(found, Found::Repository);
        assert!(
            dir.join("instructions.jsonl").is_file(),
            "{}",
            dir.display()
        );
        // 3. A package folder with a dataset comes before the repository.
        std::fs::write(pkg.join("instructions.jsonl"), "").unwrap();
        assert_eq!(
            locate(None, Some(&pkg)).unwrap(),
            (pkg.clone(), Found::Package)
        );
        // 4. The environment comes before the package.
        unsafe { std::env::set_var(DATA_ENV, &flag) };
        assert_eq!(
            locate(None, Some(&pkg)).unwrap(),
            (flag.clone(), Found::Env)
        );
        unsafe { std::env::remove_var(DATA_ENV) };
        let _ = std::fs::remove_dir_all(&tmp);
    }

    #[test]
    fn the_repository_copy_is_a_dataset() {
        assert!(holds_dataset(&repository_data_dir()));
    }
}
