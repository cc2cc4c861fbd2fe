//! The CSV metric log: one row per `log_every` environment steps.

use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};

use crate::error::{Result, TrainError};

/// One row of `train.csv`; NaN marks a quantity not measured in that interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LogRow {
    /// Environment steps so far.
    pub env_steps: usize,
    /// Gradient updates so far (PPO: minibatch steps).
    pub updates: u64,
    /// Finished training episodes so far.
    pub episodes: usize,
    /// Mean return of the last 50 training episodes (with exploration noise).
    pub train_return: f64,
    /// Reach rate of the last 50 training episodes.
    pub train_reach: f64,
    /// Mean return of the deterministic policy on the fixed evaluation episodes.
    pub eval_return: f64,
    /// Its reach rate.
    pub eval_reach: f64,
    /// Critic loss (mean since the last row; PPO: the value network's).
    pub critic_loss: f64,
    /// Batch-mean Q (PPO: NaN, it has no Q).
    pub mean_q: f64,
    /// Policy loss (PPO: the clipped surrogate's).
    pub actor_loss: f64,
    /// Lyapunov risk.
    pub lyap_risk: f64,
    /// Fraction of batch transitions satisfying all Lyapunov conditions.
    pub lyap_satisfied: f64,
    /// Lyapunov-Q regression loss.
    pub lq_loss: f64,
    /// α switched on.
    pub alpha_on: bool,
    /// Environment steps per wall second since the last row.
    pub env_steps_per_s: f64,
    /// Updates per wall second since the last row.
    pub updates_per_s: f64,
    /// Wall seconds since the run started, summed over its resumed segments.
    pub wall_s: f64,
}

/// Column names, in order.
pub const HEADER: &str = "env_steps,updates,episodes,train_return,train_reach,eval_return,eval_reach,critic_loss,mean_q,actor_loss,lyap_risk,lyap_satisfied,lq_loss,alpha_on,env_steps_per_s,updates_per_s,wall_s";

impl LogRow {
    fn to_csv(self) -> String {
        format!(
            "{},{},{},{:.4},{:.4},{:.4},{:.4},{:.6},{:.4},{:.6},{:.6},{:.6},{:.6},{},{:.1},{:.1},{:.2}",
            self.env_steps,
            self.updates,
            self.episodes,
            self.train_return,
            self.train_reach,
            self.eval_return,
            self.eval_reach,
            self.critic_loss,
            self.mean_q,
            self.actor_loss,
            self.lyap_risk,
            self.lyap_satisfied,
            self.lq_loss,
            u8::from(self.alpha_on),
            self.env_steps_per_s,
            self.updates_per_s,
            self.wall_s
        )
    }
}

/// Appends rows to a CSV file, writing the header when the file is new.
#[derive(Debug)]
pub struct MetricLog {
    path: PathBuf,
    file: File,
}

impl MetricLog {
    /// Opens `path` for appending (a resumed run continues its log).
    ///
    /// # Errors
    /// [`TrainError::Io`] naming the file.
    pub fn append(path: &Path) -> Result<MetricLog> {
        let fresh = !path.exists();
        let mut file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| TrainError::io(path, e))?;
        if fresh {
            writeln!(file, "{HEADER}").map_err(|e| TrainError::io(path, e))?;
        }
        Ok(MetricLog { path: path.into(), file })
    }

    /// Opens the log of a run resumed from its checkpoint at `env_steps`.
    ///
    /// Rows past `env_steps` were written after the checkpoint by a segment that stopped; the
    /// resumed run writes those steps again, so they move to [`superseded_path`] (appended,
    /// nothing is dropped) and the log stays one row per step count, in order. So does a last
    /// line without its newline, which a stop cut short. A stop between the two writes leaves
    /// the moved rows in both files; the next resume moves them again.
    ///
    /// # Errors
    /// [`TrainError::Io`] naming the file, or [`TrainError::Log`] for a row without a step count.
    pub fn resume(path: &Path, env_steps: usize) -> Result<MetricLog> {
        if path.exists() {
            let text = std::fs::read_to_string(path).map_err(|e| TrainError::io(path, e))?;
            let (kept, stale) = split_at_step(path, &text, env_steps)?;
            if kept.is_empty() || !stale.is_empty() {
                if !stale.is_empty() {
                    let mut old = MetricLog::append(&superseded_path(path))?;
                    let end = if stale.ends_with('\n') { "" } else { "\n" };
                    write!(old.file, "{stale}{end}").map_err(|e| TrainError::io(&old.path, e))?;
                }
                let header = format!("{HEADER}\n");
                let kept = if kept.is_empty() { header.as_str() } else { kept };
                let tmp = path.with_extension("csv.tmp");
                std::fs::write(&tmp, kept).map_err(|e| TrainError::io(&tmp, e))?;
                std::fs::rename(&tmp, path).map_err(|e| TrainError::io(path, e))?;
            }
        }
        MetricLog::append(path)
    }

    /// Writes one row and flushes it.
    ///
    /// # Errors
    /// [`TrainError::Io`] naming the file.
    pub fn write(&mut self, row: &LogRow) -> Result<()> {
        writeln!(self.file, "{}", row.to_csv())
            .and_then(|()| self.file.flush())
            .map_err(|e| TrainError::io(&self.path, e))
    }
}

/// Where [`MetricLog::resume`] moves the rows a resumed run writes again: `train.csv` →
/// `train.superseded.csv`.
#[must_use]
pub fn superseded_path(path: &Path) -> PathBuf {
    path.with_extension("superseded.csv")
}

/// Splits a log's text into the header and rows up to `env_steps`, and the rest: the rows
/// after, and a last line without its newline.
fn split_at_step<'a>(path: &Path, text: &'a str, env_steps: usize) -> Result<(&'a str, &'a str)> {
    let mut at = 0;
    for (k, line) in text.split_inclusive('\n').enumerate() {
        if !line.ends_with('\n') {
            // A cut header holds no data; the caller writes it whole.
            return Ok(if k == 0 { ("", "") } else { text.split_at(at) });
        }
        if k > 0 {
            let field = line.split(',').next().unwrap_or_default();
            let step: usize = field.trim().parse().map_err(|e| TrainError::Log {
                path: path.into(),
                line: k + 1,
                message: format!("env_steps {field:?}: {e}"),
            })?;
            if step > env_steps {
                break;
            }
        }
        at += line.len();
    }
    Ok(text.split_at(at))
}

/// Reads the columns `x` and `y` of a CSV log written by [`MetricLog`].
///
/// # Errors
/// [`TrainError::Io`], or [`TrainError::Log`] for a missing column or an unparsable value.
pub fn read_columns(path: &Path, x: &str, y: &str) -> Result<Vec<(f64, f64)>> {
    let file = File::open(path).map_err(|e| TrainError::io(path, e))?;
    let mut lines = BufReader::new(file).lines();
    let bad = |line: usize, message: String| TrainError::Log { path: path.into(), line, message };
    let header = lines
        .next()
        .transpose()
        .map_err(|e| TrainError::io(path, e))?
        .ok_or_else(|| bad(1, "empty file".into()))?;
    let cols: Vec<&str> = header.split(',').collect();
    let find = |name: &str| {
        cols.iter().position(|c| *c == name).ok_or_else(|| bad(1, format!("no column {name:?}")))
    };
    let (ix, iy) = (find(x)?, find(y)?);
    let mut out = Vec::new();
    for (k, line) in lines.enumerate() {
        let line = line.map_err(|e| TrainError::io(path, e))?;
        let f: Vec<&str> = line.split(',').collect();
        let parse = |i: usize| -> Result<f64> {
            let s = f.get(i).ok_or_else(|| bad(k + 2, format!("{} fields", f.len())))?;
            s.parse::<f64>().map_err(|e| bad(k + 2, format!("{s:?}: {e}")))
        };
        out.push((parse(ix)?, parse(iy)?));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_read_back() {
        let dir = std::env::temp_dir().join(format!("ht-log-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.csv");
        let _ = std::fs::remove_file(&path);
        let mut log = MetricLog::append(&path).unwrap();
        let mut row = LogRow {
            env_steps: 10,
            updates: 5,
            episodes: 1,
            train_return: f64::NAN,
            train_reach: 0.5,
            eval_return: 3.25,
            eval_reach: 1.0,
            critic_loss: 0.1,
            mean_q: 2.0,
            actor_loss: -1.0,
            lyap_risk: 0.01,
            lyap_satisfied: 0.99,
            lq_loss: 0.001,
            alpha_on: true,
            env_steps_per_s: 100.0,
            updates_per_s: 50.0,
            wall_s: 1.0,
        };
        log.write(&row).unwrap();
        row.env_steps = 20;
        drop(log);
        MetricLog::append(&path).unwrap().write(&row).unwrap();
        let xy = read_columns(&path, "env_steps", "eval_return").unwrap();
        assert_eq!(xy, vec![(10.0, 3.25), (20.0, 3.25)]);
        assert!(read_columns(&path, "env_steps", "nope").is_err());
    }

    #[test]
    fn a_resume_moves_the_rows_past_its_checkpoint_aside() {
        let dir = std::env::temp_dir().join(format!("ht-log-resume-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("train.csv");
        let _ = std::fs::remove_file(superseded_path(&path));
        let rows = ["0,a", "100,b", "200,c", "300,d"].map(|r| format!("{r}\n")).concat();
        std::fs::write(&path, format!("{HEADER}\n{rows}")).unwrap();
        drop(MetricLog::resume(&path, 100).unwrap());
        let kept = std::fs::read_to_string(&path).unwrap();
        assert_eq!(kept, format!("{HEADER}\n0,a\n100,b\n"));
        let moved = std::fs::read_to_string(superseded_path(&path)).unwrap();
        assert_eq!(moved, format!("{HEADER}\n200,c\n300,d\n"));
        drop(MetricLog::resume(&path, 100).unwrap());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), kept);
        std::fs::write(&path, format!("{HEADER}\n0,a\n100,b\n200,c")).unwrap();
        drop(MetricLog::resume(&path, 300).unwrap());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), kept);
        let moved = std::fs::read_to_string(superseded_path(&path)).unwrap();
        assert!(moved.ends_with("300,d\n200,c\n"), "{moved:?}");
        for cut in ["", HEADER] {
            std::fs::write(&path, cut).unwrap();
            drop(MetricLog::resume(&path, 0).unwrap());
            assert_eq!(std::fs::read_to_string(&path).unwrap(), format!("{HEADER}\n"));
        }
        assert_eq!(std::fs::read_to_string(superseded_path(&path)).unwrap(), moved);
        std::fs::write(&path, format!("{HEADER}\nx,y\n")).unwrap();
        assert!(matches!(MetricLog::resume(&path, 0), Err(TrainError::Log { line: 2, .. })));
    }
}
