//! Where a results directory came from: the dataset it was run on, the
//! prompt version and the commit of the code.
//!
//! Pair ids repeat across dataset versions (`P0001` is a different pair in
//! v2 and v3), so records from two versions must never meet in one
//! `results.jsonl`. The runner writes `run.json` beside the results on the
//! first run and, on every later run into the same directory, refuses to go
//! on when the dataset hash or the prompt version differs
//! ([`Provenance::check_resume`]). A different commit only warns: resuming
//! after a code change is common while developing, and each record already
//! says how it was made.

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::path::Path;

/// Name of the provenance file in an output directory.
pub const PROVENANCE_FILE: &str = "run.json";

/// The commit this binary was built from (`git rev-parse HEAD` at build
/// time, `-dirty` when the tree had changes), or `unknown`.
pub const COMMIT: &str = match option_env!("POINT_COMMIT") {
    Some(c) => c,
    None => "unknown",
};

/// What a results directory was made from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Provenance {
    /// SHA-256 over the dataset's instruction, pair and scenario files
    /// ([`dataset_hash`]).
    pub dataset_hash: String,
    /// The generator version of the dataset.
    pub generator_version: u32,
    /// The prompt version the LLM methods used.
    pub prompt_version: String,
    /// The commit of the code.
    pub commit: String,
}

/// Why a results directory cannot be resumed.
#[derive(Debug, thiserror::Error)]
pub enum ProvenanceError {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The directory holds results of another dataset or prompt version.
    #[error(
        "{path} was made with {what} {found}, but this run uses {expected}; its records would mix with this run's (pair ids repeat across dataset versions). Use a new --out directory, or delete {dir}"
    )]
    Mismatch {
        /// The provenance file.
        path: String,
        /// The output directory.
        dir: String,
        /// What differs (`dataset`, `prompt version`).
        what: &'static str,
        /// The value in the directory.
        found: String,
        /// The value of this run.
        expected: String,
    },
}

impl Provenance {
    /// The provenance of a run on the dataset in `data_dir`.
    pub fn of(data_dir: &Path) -> Result<Provenance, ProvenanceError> {
        Ok(Provenance {
            dataset_hash: dataset_hash(data_dir)?,
            generator_version: crate::dataset::GENERATOR_VERSION,
            prompt_version: point_llm_client::prompt::PromptVersion::default()
                .name()
                .to_string(),
            commit: COMMIT.to_string(),
        })
    }

    /// Compares with the provenance stored in `out_dir` (if any): a
    /// different dataset or prompt version is an error; a different commit
    /// is returned as a warning. With no stored provenance, writes this one.
    pub fn check_resume(&self, out_dir: &Path) -> Result<Option<String>, ProvenanceError> {
        let path = out_dir.join(PROVENANCE_FILE);
        let io = |e: std::io::Error| ProvenanceError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        };
        let stored = match std::fs::read_to_string(&path) {
            Ok(text) => text,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                let text = serde_json::to_string_pretty(self).expect("provenance serializes");
                std::fs::write(&path, text + "\n").map_err(io)?;
                return Ok(None);
            }
            Err(e) => return Err(io(e)),
        };
        let stored: Provenance =
            serde_json::from_str(&stored).map_err(|e| ProvenanceError::Io {
                path: path.display().to_string(),
                message: format!("not a provenance file: {e}"),
            })?;
        let mismatch = |what, found: &str, expected: &str| ProvenanceError::Mismatch {
            path: path.display().to_string(),
            dir: out_dir.display().to_string(),
            what,
            found: found.to_string(),
            expected: expected.to_string(),
        };
        if stored.dataset_hash != self.dataset_hash {
            return Err(mismatch(
                "dataset",
                &format!(
                    "v{} ({})",
                    stored.generator_version,
                    short(&stored.dataset_hash)
                ),
                &format!(
                    "v{} ({})",
                    self.generator_version,
                    short(&self.dataset_hash)
                ),
            ));
        }
        if stored.prompt_version != self.prompt_version {
            return Err(mismatch(
                "prompt version",
                &stored.prompt_version,
                &self.prompt_version,
            ));
        }
        Ok((stored.commit != self.commit).then(|| {
            format!(
                "{} was started at commit {}, this binary is {}; resumed records keep theirs",
                path.display(),
                stored.commit,
                self.commit
            )
        }))
    }
}

fn short(hash: &str) -> &str {
    &hash[..hash.len().min(12)]
}

/// SHA-256 over the dataset: `instructions.jsonl`, `pairs.jsonl` and every
/// scenario file, in name order, each preceded by its relative path.
pub fn dataset_hash(data_dir: &Path) -> Result<String, ProvenanceError> {
    use crate::dataset::{INSTRUCTIONS_FILE, PAIRS_FILE, SCENARIOS_DIR};
    let mut files = vec![INSTRUCTIONS_FILE.to_string(), PAIRS_FILE.to_string()];
    let dir = data_dir.join(SCENARIOS_DIR);
    let entries = std::fs::read_dir(&dir).map_err(|e| ProvenanceError::Io {
        path: dir.display().to_string(),
        message: e.to_string(),
    })?;
    let mut scenarios: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".json"))
        .map(|n| format!("{SCENARIOS_DIR}/{n}"))
        .collect();
    scenarios.sort();
    files.extend(scenarios);
    let mut h = Sha256::new();
    for rel in &files {
        let path = data_dir.join(rel);
        let bytes = std::fs::read(&path).map_err(|e| ProvenanceError::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        h.update(rel.as_bytes());
        h.update([0]);
        h.update(&bytes);
    }
    Ok(h.finalize().iter().map(|b| format!("{b:02x}")).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dataset(dir: &Path, pairs: &str) {
        std::fs::create_dir_all(dir.join("scenarios")).unwrap();
        std::fs::write(dir.join("instructions.jsonl"), "i\n").unwrap();
        std::fs::write(dir.join("pairs.jsonl"), pairs).unwrap();
        std::fs::write(dir.join("scenarios/S0001.json"), "{}\n").unwrap();
    }

    #[test]
    fn a_resume_into_another_datasets_results_is_refused() {
        let tmp = tempfile::tempdir().unwrap();
        let (v2, v3, out) = (
            tmp.path().join("v2"),
            tmp.path().join("v3"),
            tmp.path().join("out"),
        );
        dataset(&v2, "P0001 old\n");
        dataset(&v3, "P0001 new\n");
        std::fs::create_dir_all(&out).unwrap();
        let a = Provenance::of(&v2).unwrap();
        let b = Provenance::of(&v3).unwrap();
        assert_ne!(a.dataset_hash, b.dataset_hash);
        assert_eq!(a.dataset_hash.len(), 64);
        // First run writes run.json; the same dataset resumes silently.
        assert_eq!(a.check_resume(&out).unwrap(), None);
        assert_eq!(a.check_resume(&out).unwrap(), None);
        let err = b.check_resume(&out).unwrap_err().to_string();
        assert!(err.contains("was made with dataset"), "{err}");
        assert!(err.contains("new --out"), "{err}");
        // Another commit on the same dataset only warns.
        let later = Provenance {
            commit: "abc123".into(),
            ..a.clone()
        };
        assert!(
            later
                .check_resume(&out)
                .unwrap()
                .unwrap()
                .contains("abc123")
        );
        // Another prompt version is refused.
        let prompts = Provenance {
            prompt_version: "v9".into(),
            ..a
        };
        assert!(
            prompts
                .check_resume(&out)
                .unwrap_err()
                .to_string()
                .contains("prompt version v")
        );
    }

    #[test]
    fn a_missing_dataset_names_the_directory() {
        let tmp = tempfile::tempdir().unwrap();
        let err = dataset_hash(&tmp.path().join("nowhere")).unwrap_err();
        assert!(err.to_string().contains("nowhere"), "{err}");
    }
}
