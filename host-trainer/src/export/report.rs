//! The certification report: a markdown summary and a CSV of the table.

use std::fmt::Write as _;
use std::path::Path;

use monitor_core::LyapunovForm;

use crate::export::Certified;
use crate::export::error::CertifyError;
use crate::export::split::ErrorSplit;
use crate::quantize::eval::{LEVELS, QuantError, level_floor};

/// The CSV of the table: one row per key, with its check.
pub fn table_csv(c: &Certified) -> String {
    let mut out = String::from(
        "key,c,raw_radius,radius,draws,accepted,violations,worst_ratio,v_q_evaluated,bound_misses\n",
    );
    for (k, check) in c.checks.iter().enumerate() {
        let t = &c.table;
        let _ = writeln!(
            out,
            "{k},{},{},{},{},{},{},{:.4},{},{}",
            t.keys[k],
            t.raw[k],
            t.radii[k],
            check.draws,
            check.accepted,
            check.violations,
            check.worst_ratio,
            check.evaluated_q,
            check.bound_misses
        );
    }
    out
}

/// The markdown summary; `command` is the command line that produced it.
pub fn summary_markdown(c: &Certified, robot: &str, command: &str) -> String {
    let t = &c.table;
    let sum =
        |f: fn(&crate::radius::check::KeyCheck) -> usize| c.checks.iter().map(f).sum::<usize>();
    let cap = c.state_box.max_goal_norm();
    let capped = t.raw.iter().filter(|&&r| r >= 0.98 * cap).count();
    let mut md = String::new();
    let _ = writeln!(md, "# Certification of the {robot} model\n");
    let _ = writeln!(md, "Produced by `{command}`.\n");
    let form = match c.arrays.lyapunov_form {
        LyapunovForm::Network => "V is the network's output `n(s)`.".to_owned(),
        LyapunovForm::Cone { slope } => {
            format!(
                "V is the cone form `|n(s)| + {slope}·‖g‖` of the network's output (`monitor_core::form`)."
            )
        }
    };
    let _ = writeln!(md, "{form}\n");
    let _ = writeln!(md, "## State box\n\n| dim | lo | hi | inv_step |\n|---|---|---|---|");
    for (i, ((lo, hi), s)) in
        c.state_box.lo.iter().zip(&c.state_box.hi).zip(c.state_box.inv_step()).enumerate()
    {
        let _ = writeln!(md, "| {i} | {lo:.4} | {hi:.4} | {s:.3} |");
    }
    let _ = writeln!(md, "\n## Quantization error\n");
    let _ = writeln!(
        md,
        "| states | max abs V_q - V_f | mean | max action error | mean |\n|---|---|---|---|---|"
    );
    let rows = [
        ("uniform box", &c.box_error),
        ("box faces", &c.face_error),
        ("calibration", &c.calib_error),
    ];
    for (name, e) in rows {
        let _ = writeln!(
            md,
            "| {name} ({}) | {:.5} | {:.5} | {:.4} | {:.4} |",
            e.samples, e.v_max, e.v_mean, e.action_max, e.action_mean
        );
    }
    let origin =
        if c.what_if { "what-if, not measured: uncertified" } else { "measured worst × factor" };
    let _ = writeln!(
        md,
        "\nStored V error bound b = {:.5} ({origin}); monitor-core's analytic activation-rounding bound: {:.5}.\n",
        t.bound, c.rounding_bound
    );
    split_line(&mut md, &c.split);
    level_table(&mut md, &c.box_error.merge(c.face_error).merge(c.calib_error));
    let _ = writeln!(md, "## Table\n");
    let _ = writeln!(
        md,
        "{} keys from {:.5} to {:.5}; V_q over the box in [{:.5}, {:.5}]; {} points evaluated with V_f; built in {:.2} s.",
        t.keys.len(),
        t.keys[0],
        t.keys[t.keys.len() - 1],
        t.v_range.0,
        t.v_range.1,
        t.points,
        c.table_seconds
    );
    let _ = writeln!(
        md,
        "Radii run from {:.4} to {:.4} m; {capped} keys reach the box's goal-norm cap {cap:.4} m.\n",
        t.radii[0],
        t.radii[t.radii.len() - 1]
    );
    let _ = writeln!(md, "## Independent check\n");
    let _ = writeln!(
        md,
        "| draws | in L_f(C) | violations | worst norm/radius | V_q evaluated | V_f − V_q > b |\n|---|---|---|---|---|---|"
    );
    let worst = c.checks.iter().map(|k| k.worst_ratio).fold(0.0, f32::max);
    let _ = writeln!(
        md,
        "| {} | {} | {} | {worst:.4} | {} | {} |",
        sum(|k| k.draws),
        sum(|k| k.accepted),
        sum(|k| k.violations),
        sum(|k| k.evaluated_q),
        sum(|k| k.bound_misses)
    );
    let _ = writeln!(
        md,
        "\nChecked in {:.2} s. Per-key numbers: the CSV beside this file.",
        c.check_seconds
    );
    md
}

/// Which rounding the error comes from ([`crate::export::split`]).
fn split_line(md: &mut String, s: &ErrorSplit) {
    let _ = writeln!(
        md,
        "Where it comes from, each rounding in turn over {} uniform box states (max abs; they need not add): int8 weights {:.5}, then int8 inputs {:.5}, then int8 hidden activations with their saturation and fixed-point multipliers {:.5}.\n",
        s.samples, s.weights, s.inputs, s.activations
    );
}

/// Writes `<stem>.md` and `<stem>.csv`.
///
/// # Errors
/// [`CertifyError::Io`] naming the file.
pub fn write_report(
    c: &Certified,
    robot: &str,
    command: &str,
    stem: &Path,
) -> Result<(), CertifyError> {
    let write = |ext: &str, text: String| {
        let path = stem.with_extension(ext);
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)
                .map_err(|source| CertifyError::Io { path: dir.to_owned(), source })?;
        }
        std::fs::write(&path, text).map_err(|source| CertifyError::Io { path, source })
    };
    write("md", summary_markdown(c, robot, command))?;
    write("csv", table_csv(c))
}

/// The V error per level of `V_f`, over every state measured: where in V's range the
/// one bound `b` is needed.
fn level_table(md: &mut String, e: &QuantError) {
    let _ = writeln!(md, "By level of V_f, all three draws:\n");
    let _ = writeln!(md, "| V_f | states | max abs V_q - V_f |\n|---|---|---|");
    for (i, &(max, states)) in e.by_level.iter().enumerate().filter(|(_, l)| l.1 > 0) {
        let range = match (level_floor(i), level_floor(i + 1).filter(|_| i + 1 < LEVELS)) {
            (None, Some(hi)) => format!("< {hi}"),
            (Some(lo), Some(hi)) => format!("{lo} – {hi}"),
            (Some(lo), None) => format!("≥ {lo}"),
            (None, None) => "all".to_owned(),
        };
        let _ = writeln!(md, "| {range} | {states} | {max:.5} |");
    }
    let _ = writeln!(md);
}
