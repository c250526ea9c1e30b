//! Reads a study folder back (a shard's, a whole study's or a merge's):
//! its manifest, the copies of its study file and base config, and its
//! tables, into the designs `merge` combines. Every number is read back to
//! the bit (the tables write shortest round-trip forms), so that writing
//! the merged designs again gives the same bytes as the unsharded study.

use std::path::{Path, PathBuf};

use crate::study::{
    DesignResult, DesignStatus, Manifest, Metrics, ShardResults, Study, MANIFEST_KIND,
};
use crate::sweep::{Direction, SweepPoint, CSV_BACK_COLUMNS, CSV_COLUMNS};

/// File names in a study folder.
pub const MANIFEST: &str = "manifest.json";
/// The designs table.
pub const DESIGNS: &str = "designs.csv";
/// The points table.
pub const POINTS: &str = "points.csv";
/// The copy of the study file.
pub const STUDY_COPY: &str = "study.toml";
/// The copy of the base config.
pub const BASE_COPY: &str = "base.toml";

/// Why a study folder cannot be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyFolderError {
    /// Not a study folder.
    #[error("{folder}: not a gearbounce study folder: {why}")]
    NotStudy {
        /// The folder.
        folder: PathBuf,
        /// Why.
        why: String,
    },
    /// A file of it is missing or not a regular file.
    #[error(transparent)]
    File(#[from] super::ArchiveError),
    /// A file of it could not be read.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        cause: std::io::Error,
    },
    /// A table that does not read.
    #[error("{path}: line {line}: {why}")]
    Table {
        /// The file.
        path: PathBuf,
        /// Line (1-based).
        line: u64,
        /// Why.
        why: String,
    },
    /// Its copies of the study file and base config do not parse.
    #[error("{folder}: its study files: {cause}")]
    Study {
        /// The folder.
        folder: PathBuf,
        /// Why.
        cause: Box<crate::study::StudyError>,
    },
    /// Its copies hash differently from its manifest: edited since.
    #[error("{folder}: its study.toml and base.toml hash to {found}, but its manifest says {expected}: the folder was changed after it was written")]
    Altered {
        /// The folder.
        folder: PathBuf,
        /// Hash in the manifest.
        expected: String,
        /// Hash of the copies.
        found: String,
    },
}

fn read(path: &Path) -> Result<String, StudyFolderError> {
    let bytes = super::read_regular(path, super::DEFAULT_MAX_FILE_BYTES)?;
    String::from_utf8(bytes).map_err(|_| StudyFolderError::Io {
        path: path.to_path_buf(),
        cause: std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8 text"),
    })
}

/// The manifest of `folder`: `manifest.json`, or the marked one an
/// interrupted or failed run left.
pub fn manifest(folder: &Path) -> Result<(Manifest, String), StudyFolderError> {
    // A folder, not anything else under that name (never opened here).
    if let Ok(m) = std::fs::metadata(folder) {
        if !m.is_dir() {
            return Err(StudyFolderError::NotStudy {
                folder: folder.to_path_buf(),
                why: format!(
                    "it is {}, not a folder",
                    crate::input::file_kind(m.file_type())
                ),
            });
        }
    }
    let names = [
        MANIFEST,
        "manifest.interrupted.json",
        "manifest.failed.json",
    ];
    let Some((path, name)) = names
        .iter()
        .map(|n| (folder.join(n), *n))
        .find(|(p, _)| p.exists())
    else {
        return Err(StudyFolderError::NotStudy {
            folder: folder.to_path_buf(),
            why: format!("it has no {MANIFEST}"),
        });
    };
    let text = read(&path)?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| StudyFolderError::NotStudy {
        folder: folder.to_path_buf(),
        why: format!("{name}: {e}"),
    })?;
    if m.kind != MANIFEST_KIND {
        return Err(StudyFolderError::NotStudy {
            folder: folder.to_path_buf(),
            why: format!("{name} is of kind {:?}", m.kind),
        });
    }
    // The marked name wins over what it says inside.
    let status = match name {
        MANIFEST => m.status.clone(),
        "manifest.failed.json" => "failed".to_string(),
        _ => "interrupted".to_string(),
    };
    Ok((m, status))
}

/// The study a folder holds, from its copies of the study file and base
/// config, checked against its manifest's hash.
pub fn study_of(folder: &Path) -> Result<Study, StudyFolderError> {
    let (m, _) = manifest(folder)?;
    let study_text = read(&folder.join(STUDY_COPY))?;
    let base_text = read(&folder.join(BASE_COPY))?;
    let origin = folder.join(STUDY_COPY).display().to_string();
    let study = Study::from_texts(
        &study_text,
        &base_text,
        &origin,
        &folder.join(BASE_COPY).display().to_string(),
        &m.study,
    )
    .map_err(|cause| StudyFolderError::Study {
        folder: folder.to_path_buf(),
        cause: Box::new(cause),
    })?;
    if study.hash != m.study_hash {
        return Err(StudyFolderError::Altered {
            folder: folder.to_path_buf(),
            expected: m.study_hash,
            found: study.hash,
        });
    }
    Ok(study)
}

/// The folder's table `name`, or the marked one an interrupted run left.
fn table_path(folder: &Path, name: &str, status: &str) -> PathBuf {
    let plain = folder.join(name);
    if status == "complete" {
        return plain;
    }
    let marked = crate::output::marked_path(
        &plain,
        if status == "failed" {
            crate::output::Completion::Failed
        } else {
            crate::output::Completion::Interrupted
        },
    );
    if marked.exists() {
        marked
    } else {
        plain
    }
}

/// A table's header and its rows, each with its line number.
type Table = (Vec<String>, Vec<(u64, Vec<String>)>);

fn records(path: &Path) -> Result<Table, StudyFolderError> {
    let text = read(path)?;
    let mut r = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(text.as_bytes());
    let bad = |line: u64, why: String| StudyFolderError::Table {
        path: path.to_path_buf(),
        line,
        why,
    };
    let header: Vec<String> = r
        .headers()
        .map_err(|e| bad(1, e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut rows = Vec::new();
    for rec in r.records() {
        let rec = rec.map_err(|e| bad(e.position().map_or(0, |p| p.line()), e.to_string()))?;
        let line = rec.position().map_or(0, |p| p.line());
        rows.push((line, rec.iter().map(str::to_string).collect()));
    }
    Ok((header, rows))
}

/// Reads the designs of a study folder whose study is `study`.
pub fn read_shard(folder: &Path, study: &Study) -> Result<ShardResults, StudyFolderError> {
    let (m, status) = manifest(folder)?;
    let factors: Vec<String> = study.file.factors.iter().map(|f| f.key.clone()).collect();
    let metric_names = study.metric_names();
    let loads = study.file.plan.loads_n();
    // designs.csv
    let path = table_path(folder, crate::archive::study::DESIGNS, &status);
    let (header, rows) = records(&path)?;
    let mut expected = vec!["design".to_string()];
    expected.extend(factors.iter().cloned());
    expected.extend(metric_names.iter().cloned());
    expected.extend(["rank".to_string(), "status".to_string()]);
    let table = |line: u64, why: String| StudyFolderError::Table {
        path: path.clone(),
        line,
        why,
    };
    if header != expected {
        return Err(table(
            1,
            format!("expected the header {}", expected.join(",")),
        ));
    }
    let nf = factors.len();
    let mut designs = Vec::new();
    for (line, f) in rows {
        let num = |i: usize| -> Result<Option<f64>, StudyFolderError> {
            if f[i].is_empty() {
                Ok(None)
            } else {
                f[i].parse::<f64>().map(Some).map_err(|_| {
                    table(line, format!("{} is not a number: {:?}", expected[i], f[i]))
                })
            }
        };
        let design: usize = f[0]
            .parse()
            .map_err(|_| table(line, format!("design is not a whole number: {:?}", f[0])))?;
        let status_text = &f[expected.len() - 1];
        let status = DesignStatus::from_text(status_text).ok_or_else(|| {
            table(
                line,
                format!("status {status_text:?} is not ok, rejected: … or failed: …"),
            )
        })?;
        let metrics = if status == DesignStatus::Ok {
            let at = |name: &str| 1 + nf + metric_names.iter().position(|n| n == name).unwrap_or(0);
            let per_load = |prefix: &str| -> Result<Vec<Option<f64>>, StudyFolderError> {
                loads
                    .iter()
                    .map(|&l| num(at(&format!("{prefix}{}N", crate::config::trim_number(l)))))
                    .collect()
            };
            let first = per_load("first_bounce_hz_")?;
            let last = per_load("last_bounce_hz_")?;
            let te = per_load("static_te_pp_um_")?;
            Some(Metrics {
                worst_dynamic_factor: num(at("worst_dynamic_factor"))?.unwrap_or(f64::NAN),
                bounce_fraction: num(at("bounce_fraction"))?.unwrap_or(f64::NAN),
                max_bearing_force_pp_n: num(at("max_bearing_force_pp_n"))?.unwrap_or(f64::NAN),
                first_bounce_hz: first,
                last_bounce_hz: last,
                static_te_pp_um: te.into_iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
            })
        } else {
            None
        };
        designs.push(DesignResult {
            design,
            values: f[1..1 + nf].to_vec(),
            status,
            metrics,
            points: Vec::new(),
        });
    }
    // points.csv
    let path = table_path(folder, POINTS, &status);
    let (header, rows) = records(&path)?;
    let sweep: Vec<&str> = CSV_COLUMNS.split(',').collect();
    let mut plain = vec!["design".to_string()];
    plain.extend(factors.iter().cloned());
    plain.extend(sweep.iter().map(|s| s.to_string()));
    let mut with_back = plain.clone();
    with_back.extend(CSV_BACK_COLUMNS.split(',').map(str::to_string));
    let back = header == with_back;
    let table = |line: u64, why: String| StudyFolderError::Table {
        path: path.clone(),
        line,
        why,
    };
    if !back && header != plain {
        return Err(table(1, format!("expected the header {}", plain.join(","))));
    }
    let at = 1 + nf;
    for (line, f) in rows {
        let design: usize = f[0]
            .parse()
            .map_err(|_| table(line, format!("design is not a whole number: {:?}", f[0])))?;
        let p = parse_point(&f[at..], back).map_err(|why| table(line, why))?;
        match designs.iter_mut().find(|d| d.design == design) {
            Some(d) => d.points.push(p),
            None => {
                return Err(table(
                    line,
                    format!("design {design} is not in designs.csv"),
                ))
            }
        }
    }
    Ok(ShardResults {
        folder: folder.display().to_string(),
        shard: m.shard,
        hash: m.study_hash,
        status,
        designs,
    })
}

/// A sweep point from its table fields.
fn parse_point(f: &[String], back: bool) -> Result<SweepPoint, String> {
    let names: Vec<&str> = CSV_COLUMNS.split(',').collect();
    let num = |i: usize| -> Result<f64, String> {
        f[i].parse::<f64>()
            .map_err(|_| format!("{} is not a number: {:?}", names[i], f[i]))
    };
    let whole = |i: usize| -> Result<u64, String> {
        f[i].parse::<u64>()
            .map_err(|_| format!("{} is not a whole number: {:?}", names[i], f[i]))
    };
    let direction = match f[2].as_str() {
        "up" => Direction::Up,
        "down" => Direction::Down,
        other => return Err(format!("direction {other:?} is not up or down")),
    };
    let settled = match f[8].as_str() {
        "true" => true,
        "false" => false,
        other => return Err(format!("settled {other:?} is not true or false")),
    };
    let (back_flank_impacts, impact_regime) = if back && !f[10].is_empty() {
        let n = f[10]
            .parse::<usize>()
            .map_err(|_| format!("back_flank_impacts is not a whole number: {:?}", f[10]))?;
        let r = crate::sim::ImpactRegime::ALL
            .into_iter()
            .find(|r| r.as_str() == f[11])
            .ok_or_else(|| {
                format!(
                    "impact_regime {:?} is not none, single_sided or double_sided",
                    f[11]
                )
            })?;
        (Some(n), Some(r))
    } else {
        (None, None)
    };
    Ok(SweepPoint {
        mesh_frequency_hz: num(0)?,
        mean_load_n: num(1)?,
        direction,
        max_contact_force_n: num(3)?,
        dynamic_factor: num(4)?,
        pinion_bearing_force_pp_n: num(5)?,
        loss_of_contact_fraction: num(6)?,
        loss_of_contact_events: whole(7)? as usize,
        settled,
        meshes_run: whole(9)?,
        back_flank_impacts,
        impact_regime,
    })
}
