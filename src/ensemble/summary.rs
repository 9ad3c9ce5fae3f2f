//! The ensemble stage's printed summary: the ensemble table and the collapse metric as aligned text.

use std::fmt::Write as _;

use super::collapse::CollapseRow;
use super::rows::EnsembleRow;

/// The ensemble rows as a text table (L, h, Γ, ε, R, N_a, φ, −Tr Σ, Δφ√N_a, measured ε).
pub fn ensemble_table(rows: &[EnsembleRow]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:>6} {:>4} {:>6} {:>7} {:>3} {:>6} {:>15} {:>15} {:>13} {:>15}",
        "L", "h", "Γ", "ε(Eq.2)", "R", "N_a", "φ ± sd", "−TrΣ ± sd", "Δφ√N_a", "ε measured"
    );
    for r in rows {
        let _ = writeln!(
            out,
            "{:>6} {:>4} {:>6} {:>7.3} {:>3} {:>6.1} {:>8.4} ± {:<6.4} {:>7.2} ± {:<5.2} {:>6.3} ± {:<4.3} {:>7.2} ± {:<5.2}",
            r.width,
            r.height,
            r.gamma,
            r.eps_eq2,
            r.realizations,
            r.n_a,
            r.phi.mean,
            r.phi.err,
            -r.tr.mean,
            r.tr.err,
            r.dphi_sqrt_na.mean,
            r.dphi_sqrt_na.err,
            r.eps_measured.mean,
            r.eps_measured.err
        );
    }
    out
}

/// The collapse metric rows as a text table, after a blank line and a heading.
pub fn collapse_table(rows: &[CollapseRow]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "\ncollapse of the h-curves (mean max−min spread on the common range; ratio < 1: within error bars)"
    );
    let _ = writeln!(
        out,
        "{:>6} {:>9} {:>13} {:>3} {:>17} {:>10} {:>10} {:>7}",
        "L", "observable", "axis", "h's", "range", "spread", "mean err", "ratio"
    );
    for c in rows {
        let _ = writeln!(
            out,
            "{:>6} {:>9} {:>13} {:>3} {:>8.3}–{:<8.3} {:>10.5} {:>10.5} {:>7}",
            c.width,
            c.observable,
            c.axis,
            c.curves,
            c.x_lo,
            c.x_hi,
            c.spread,
            c.mean_err,
            if c.mean_err > 0.0 {
                format!("{:.2}", c.spread / c.mean_err)
            } else {
                "–".into()
            }
        );
    }
    out
}
