//! Command-line interface: one clap subcommand per stage; each handler parses its flags, calls the
//! library and reports.

use clap::{Args, Parser, Subcommand};

use crate::bench;

/// tapas — Tapped Packing Analysis Suite.
#[derive(Debug, Parser)]
#[command(name = "tapas", version, about, propagate_version = true)]
pub struct Cli {
    /// The stage to run.
    #[command(subcommand)]
    pub command: Command,
}

/// The stages.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Engine throughput (particle-steps per second) on settled packs, at rest and during a tap.
    Bench(BenchArgs),
}

/// Flags of `tapas bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Steps timed per case.
    #[arg(long, default_value_t = 20_000)]
    pub steps: u64,
    /// Cap on the settling steps of each prepared pack.
    #[arg(long, default_value_t = 400_000)]
    pub settle_cap: u64,
    /// Only the N = 546 systems (skips N = 2132).
    #[arg(long)]
    pub quick: bool,
}

/// Runs the parsed command.
pub fn run(cli: Cli) -> anyhow::Result<()> {
    match cli.command {
        Command::Bench(a) => run_bench(&a),
    }
}

fn run_bench(a: &BenchArgs) -> anyhow::Result<()> {
    let mut systems = bench::default_systems();
    if a.quick {
        systems.retain(|s| s.n < 1000);
    }
    eprintln!("{}", bench::header());
    let rows = bench::run(&systems, a.steps, a.settle_cap, |line| eprintln!("{line}"))?;
    println!("{}", bench::header());
    for r in &rows {
        println!("{}", bench::format_row(r));
    }
    for pair in rows.chunks(2) {
        if let [one, two] = pair {
            println!(
                "{:<20} {:<10} 2 threads / 1 thread = {:.2}",
                one.system,
                one.phase,
                two.particle_steps_per_s / one.particle_steps_per_s
            );
        }
    }
    Ok(())
}
