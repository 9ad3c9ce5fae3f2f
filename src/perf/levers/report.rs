//! The levers report as Markdown: the system, then the paired settle table and the chain table.

use std::fmt::Write as _;

use super::measure::{Measured, Sample, SeedRun};
use super::settings::LeversParams;
use super::stats::{mean, mean_se_autocorrelated, mean_se_indep, pooled_mean_se};

/// The report, as Markdown: the system, the paired settle table and the chain table, each row a lever per
/// Γ with its cost, its speed-up and the change of ⟨φ_conf⟩, ⟨Tr Σ⟩, Δφ and ⟨z_cm⟩ against the reference.
pub fn report(p: &LeversParams, m: &Measured) -> String {
    let mut s = String::new();
    let seeds: Vec<String> = p.seeds.iter().map(u64::to_string).collect();
    let _ = writeln!(
        s,
        "System: quasi-2D, L = {}, h = {}, N = {}; layer D = {}, T = {}, margin {}; Γ = {:?}; {} taps per Γ \
         averaged after {} discarded; seed{} {}{}. Cost = CPU seconds per static configuration (cycle + \
         settle), one core.\n",
        p.width,
        p.height,
        p.n_grains(),
        p.layer.depth,
        p.layer.thickness,
        p.layer.wall_margin,
        p.gammas,
        p.taps_per_gamma,
        p.warmup,
        if seeds.len() > 1 { "s" } else { "" },
        seeds.join(", "),
        if seeds.len() > 1 {
            " (independent repetitions, pooled: taps of all seeds per Γ)"
        } else {
            ""
        }
    );
    let seeds_of = |cached: &dyn Fn(&SeedRun) -> bool| -> Vec<String> {
        m.runs
            .iter()
            .filter(|r| cached(r))
            .map(|r| r.seed.to_string())
            .collect()
    };
    let mut cached = Vec::new();
    let reference = seeds_of(&|r| r.reference_cached);
    if !reference.is_empty() {
        cached.push(format!("the reference (seeds {})", reference.join(", ")));
    }
    for (c, v) in p.chains.iter().enumerate() {
        let seeds = seeds_of(&|r| r.chains_cached[c]);
        if !seeds.is_empty() {
            cached.push(format!("{} (seeds {})", v.name, seeds.join(", ")));
        }
    }
    if !cached.is_empty() {
        let _ = writeln!(
            s,
            "Read from the cache, each after its first tap was run again and matched bit for bit (costs are \
             those of the run that computed them): {}.\n",
            cached.join("; ")
        );
    }
    let _ = writeln!(
        s,
        "### Settle levers (paired: every variant settles from the same post-cycle state)\n\n\
         Δ = variant − reference, mean over taps ± its standard error. `SE_ref` is the standard error of the \
         reference's stationary mean from the same taps: a lever is within error when |Δ| < SE_ref. `moved` \
         = taps whose final state differs from the reference's by more than 0.01 d somewhere.\n"
    );
    let _ = writeln!(
        s,
        "| Γ | variant | settle steps | cost (s) | speed-up | Δ⟨φ⟩ | Δ⟨Tr Σ⟩ | Δ⟨z_cm⟩ | moved | capped |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for (g, &gamma) in p.gammas.iter().enumerate() {
        // Paired differences are independent across taps and seeds: all taps of all seeds together.
        let taps: Vec<&Vec<Sample>> = m.runs.iter().flat_map(|r| &r.paired[g]).collect();
        let col =
            |v: usize, f: &dyn Fn(&Sample) -> f64| -> Vec<f64> { taps.iter().map(|t| f(&t[v])).collect() };
        // A stationary mean is per seed (its taps are correlated), then pooled.
        let stat = |f: &dyn Fn(&Sample) -> f64| {
            pooled_mean_se(
                m.runs
                    .iter()
                    .map(|r| r.paired[g].iter().map(|t| f(&t[0])).collect()),
            )
        };
        let ref_cost = mean(col(0, &|x| x.cpu).into_iter());
        let (phi_ref, phi_se) = stat(&|x| x.obs.phi);
        let (tr_ref, tr_se) = stat(&|x| x.obs.trace);
        let (z_ref, z_se) = stat(&|x| x.obs.zcm);
        for (v, var) in p.settles.iter().enumerate() {
            let cost = mean(col(v, &|x| x.cpu).into_iter());
            let steps = mean(col(v, &|x| x.settle_steps as f64).into_iter());
            let moved = taps.iter().filter(|t| t[v].max_shift > 0.01).count();
            let capped = taps.iter().filter(|t| !t[v].reached).count();
            let diff = |f: &dyn Fn(&Sample) -> f64| {
                let d: Vec<f64> = taps.iter().map(|t| f(&t[v]) - f(&t[0])).collect();
                mean_se_indep(&d)
            };
            let (dphi, dphi_se) = diff(&|x| x.obs.phi);
            let (dtr, dtr_se) = diff(&|x| x.obs.trace);
            let (dz, dz_se) = diff(&|x| x.obs.zcm);
            if v == 0 {
                let _ = writeln!(
                    s,
                    "| {gamma} | {} | {steps:.0} | {cost:.2} | 1 | ⟨φ⟩ = {phi_ref:.4} (SE_ref {phi_se:.4}) | ⟨Tr Σ⟩ = {tr_ref:.3} (SE_ref {tr_se:.3}) | ⟨z_cm⟩ = {z_ref:.4} (SE_ref {z_se:.4}) | – | {capped} |",
                    var.name
                );
            } else {
                let _ = writeln!(
                    s,
                    "| {gamma} | {} | {steps:.0} | {cost:.2} | {:.2} | {dphi:+.5} ± {dphi_se:.5} | {dtr:+.4} ± {dtr_se:.4} | {dz:+.5} ± {dz_se:.5} | {moved}/{} | {capped} |",
                    var.name,
                    ref_cost / cost,
                    taps.len()
                );
            }
        }
    }
    if !p.chains.is_empty() {
        let _ = writeln!(
            s,
            "\n### Chain levers (separate chains from their own prepared pack)\n\n\
             Stationary means ± standard error (corrected for tap-to-tap correlation; with several seeds, the \
             mean of the seeds' means and its pooled error); Δ against the reference chain of the paired run, \
             ± the combined error. Δφ is the standard deviation of φ_conf over taps (pooled within seeds).\n"
        );
        let _ = writeln!(
            s,
            "| Γ | variant | settle steps | cost (s) | speed-up | ⟨φ⟩ | Δ⟨φ⟩ | Δφ | ⟨Tr Σ⟩ | Δ⟨Tr Σ⟩ | ⟨z_cm⟩ | Δ⟨z_cm⟩ | capped |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        );
        for (g, &gamma) in p.gammas.iter().enumerate() {
            // rows[c][k]: chain c (0 = the paired run's reference) of seed k.
            let mut rows: Vec<Vec<Vec<Sample>>> = vec![
                m.runs
                    .iter()
                    .map(|r| r.paired[g].iter().map(|t| t[0]).collect())
                    .collect(),
            ];
            for c in 0..p.chains.len() {
                rows.push(m.runs.iter().map(|r| r.chains[c][g].clone()).collect());
            }
            let names = std::iter::once("reference").chain(p.chains.iter().map(|c| c.name.as_str()));
            let stats = |seeds: &[Vec<Sample>], f: &dyn Fn(&Sample) -> f64| {
                pooled_mean_se(seeds.iter().map(|taps| taps.iter().map(f).collect()))
            };
            let sd = |seeds: &[Vec<Sample>]| {
                let var = seeds
                    .iter()
                    .map(|taps| {
                        let (m, _) =
                            mean_se_autocorrelated(&taps.iter().map(|x| x.obs.phi).collect::<Vec<_>>());
                        let n = taps.len() as f64;
                        taps.iter().map(|x| (x.obs.phi - m).powi(2)).sum::<f64>() / (n - 1.0)
                    })
                    .sum::<f64>()
                    / seeds.len() as f64;
                var.sqrt()
            };
            let all = |seeds: &[Vec<Sample>], f: &dyn Fn(&Sample) -> f64| mean(seeds.iter().flatten().map(f));
            let (phi0, phi0_se) = stats(&rows[0], &|x| x.obs.phi);
            let (tr0, tr0_se) = stats(&rows[0], &|x| x.obs.trace);
            let (z0, z0_se) = stats(&rows[0], &|x| x.obs.zcm);
            let cost0 = all(&rows[0], &|x| x.cpu);
            for (seeds, name) in rows.iter().zip(names) {
                let (phi, phi_se) = stats(seeds, &|x| x.obs.phi);
                let (tr, tr_se) = stats(seeds, &|x| x.obs.trace);
                let (z, z_se) = stats(seeds, &|x| x.obs.zcm);
                let cost = all(seeds, &|x| x.cpu);
                let steps = all(seeds, &|x| x.settle_steps as f64);
                let capped = seeds.iter().flatten().filter(|x| !x.reached).count();
                let _ = writeln!(
                    s,
                    "| {gamma} | {name} | {steps:.0} | {cost:.2} | {:.2} | {phi:.4} ± {phi_se:.4} | {:+.4} ± {:.4} | {:.4} | {tr:.3} ± {tr_se:.3} | {:+.3} ± {:.3} | {z:.4} ± {z_se:.4} | {:+.4} ± {:.4} | {capped} |",
                    cost0 / cost,
                    phi - phi0,
                    phi_se.hypot(phi0_se),
                    sd(seeds),
                    tr - tr0,
                    tr_se.hypot(tr0_se),
                    z - z0,
                    z_se.hypot(z0_se),
                );
            }
        }
    }
    s
}
