//! The interoperability commands: `tapas import lammps`, `tapas export xyz | lammps-data`, `tapas info`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::{Args, Subcommand, ValueEnum};

use crate::interop::contacts::{LAMMPS_LAYOUT, LIGGGHTS_LAYOUT, parse_layout};
use crate::interop::import::{Axes, ImportOptions, import};
use crate::interop::run_writer::hive_dir;
use crate::interop::tap_sources::{Pattern, read_manifest};
use crate::interop::{export_lammps_data, export_xyz};
use crate::io::inspect;

/// `tapas import …`.
#[derive(Debug, Subcommand)]
pub enum ImportCmd {
    /// LAMMPS or LIGGGHTS text dumps (custom for configurations, local for contacts) into a run directory.
    Lammps(ImportLammpsArgs),
}

/// Which program wrote the dumps (sets the default contact columns).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Program {
    /// LAMMPS: `compute property/local patom1 patom2` + `compute pair/local dist fx fy fz p1 p2 p3`.
    Lammps,
    /// LIGGGHTS: `compute pair/gran/local id force`.
    Liggghts,
}

/// A source axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Axis {
    /// x.
    X,
    /// y.
    Y,
    /// z.
    Z,
}

/// Flags of `tapas import lammps`.
#[derive(Debug, Args)]
pub struct ImportLammpsArgs {
    /// Configuration dumps (with --pattern; directories are searched for matching names).
    pub files: Vec<PathBuf>,
    /// CSV with columns file, gamma, tap (optionally amplitude, omega); rows naming one file take its frames in order.
    #[arg(long, conflicts_with = "pattern")]
    pub manifest: Option<PathBuf>,
    /// File-name pattern giving Γ and tap, e.g. 'cfg.G{gamma}.k{tap}.txt' ({tap}: the run's tap index), or
    /// 'cfg.G{gamma}.k{k}.txt' ({k}: the tap within its Γ; the run's order then comes from the dumps'
    /// timesteps).
    #[arg(long)]
    pub pattern: Option<String>,
    /// `dump local` files of the contacts, matched to the configurations by timestep.
    #[arg(long, num_args = 1..)]
    pub contacts: Vec<PathBuf>,
    /// Meaning of each contact column: id1, id2, fnx fny fnz, ftx fty ftz, or fx fy fz (total), `_` to skip
    /// [default: lammps id1,id2,_,fnx,fny,fnz,ftx,fty,ftz; liggghts id1,id2,_,fx,fy,fz].
    #[arg(long)]
    pub contact_columns: Option<String>,
    /// Program that wrote the dumps.
    #[arg(long, value_enum, default_value_t = Program::Lammps)]
    pub program: Program,
    /// LAMMPS log with `SETTLED step=…` and `TAPRESULT … s0=… ncyc=… steps_trans=… steps_total=…` lines.
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Cell width L [d] (side walls at 0 and L along the width axis).
    #[arg(long)]
    pub width: f64,
    /// Cell thickness [d].
    #[arg(long, default_value_t = 1.1)]
    pub thickness: f64,
    /// Source axis that is vertical (LAMMPS 2D: y).
    #[arg(long, value_enum, default_value_t = Axis::Z)]
    pub vertical: Axis,
    /// Source axis across the cell's thickness (LAMMPS 2D: z).
    #[arg(long, value_enum, default_value_t = Axis::Y)]
    pub thickness_axis: Axis,
    /// Tap angular frequency ω [sqrt(g/d)] where the manifest has none [default: 2π·33 Hz·sqrt(1 mm/g)].
    #[arg(long)]
    pub omega: Option<f64>,
    /// Mean kinetic energy per grain below which a dump with velocities counts as static [m g d].
    #[arg(long, default_value_t = 1e-6)]
    pub ke_threshold: f64,
    /// Time step of the source run (for the cycle length where the log does not give it).
    #[arg(long, default_value_t = 1e-4)]
    pub dt: f64,
    /// Run directory to create.
    #[arg(long, required_unless_present = "tree")]
    pub out: Option<PathBuf>,
    /// Campaign tree: the run goes to TREE/L=…/h=…/realization=R.
    #[arg(long, requires = "realization", conflicts_with = "out")]
    pub tree: Option<PathBuf>,
    /// Realization index inside --tree.
    #[arg(long)]
    pub realization: Option<u32>,
    /// Replace an existing run directory.
    #[arg(long)]
    pub force: bool,
}

/// `tapas export …`.
#[derive(Debug, Subcommand)]
pub enum ExportCmd {
    /// Extended XYZ (OVITO, ASE): one frame per tap, with the stages' per-grain columns.
    Xyz(ExportXyzArgs),
    /// A LAMMPS data file (atom_style sphere) of one configuration.
    LammpsData(ExportDataArgs),
}

/// Flags of `tapas export xyz`.
#[derive(Debug, Args)]
pub struct ExportXyzArgs {
    /// Run directory.
    pub run: PathBuf,
    /// Taps to write (default: all).
    #[arg(long, num_args = 1..)]
    pub tap: Vec<u32>,
    /// Output file [default: RUN/configs.xyz].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Flags of `tapas export lammps-data`.
#[derive(Debug, Args)]
pub struct ExportDataArgs {
    /// Run directory.
    pub run: PathBuf,
    /// Tap to write.
    #[arg(long)]
    pub tap: u32,
    /// Output file [default: RUN/tap_K.data].
    #[arg(long)]
    pub out: Option<PathBuf>,
}

/// Flags of `tapas info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// Run directory or campaign tree.
    pub path: PathBuf,
    /// Print JSON instead of the text summary.
    #[arg(long)]
    pub json: bool,
}

fn axis_index(a: Axis) -> usize {
    match a {
        Axis::X => 0,
        Axis::Y => 1,
        Axis::Z => 2,
    }
}

pub(super) fn run_import(cmd: &ImportCmd) -> anyhow::Result<()> {
    let ImportCmd::Lammps(a) = cmd;
    let t0 = Instant::now();
    let entries = match (&a.manifest, &a.pattern) {
        (Some(m), _) => read_manifest(m)?,
        (None, Some(p)) => Pattern::parse(p)?.entries(&a.files)?,
        (None, None) => {
            anyhow::bail!("give --manifest FILE or --pattern 'NAME{{gamma}}…{{tap}}…' for the configurations")
        }
    };
    let layout_text = a.contact_columns.clone().unwrap_or_else(|| {
        match a.program {
            Program::Lammps => LAMMPS_LAYOUT,
            Program::Liggghts => LIGGGHTS_LAYOUT,
        }
        .to_string()
    });
    let omega = a
        .omega
        .unwrap_or(2.0 * std::f64::consts::PI * 33.0 * (1e-3_f64 / 9.81).sqrt());
    if !(a.width.is_finite() && a.width > 0.0) {
        anyhow::bail!("--width {}: a cell width > 0 is needed", a.width);
    }
    let n_hint = entries.len();
    let mut opts = ImportOptions {
        program: format!("{:?}", a.program).to_lowercase(),
        entries,
        contacts: a.contacts.clone(),
        layout: parse_layout(&layout_text)?,
        log: a.log.clone(),
        width: a.width,
        thickness: a.thickness,
        axes: Axes::new(axis_index(a.vertical), axis_index(a.thickness_axis))?,
        omega,
        ke_threshold: a.ke_threshold,
        dt: a.dt,
        out: a.out.clone().unwrap_or_default(),
        force: a.force,
    };
    if let (Some(tree), Some(r)) = (&a.tree, a.realization) {
        // The grain count sets h in the path: read it from the first configuration.
        let first = &opts.entries[0].file;
        let frames = crate::interop::lammps_dump::read_frames(first)?;
        opts.out = hive_dir(tree, a.width, frames[0].rows(), r);
    }
    let done = import(&opts).with_context(|| format!("importing {n_hint} configuration(s)"))?;
    println!(
        "import: {} configurations × {} grains, {} contacts → {} ({:.2} s)",
        done.configs,
        done.grains,
        done.contacts,
        done.dir.display(),
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

pub(super) fn run_export(cmd: &ExportCmd) -> anyhow::Result<()> {
    match cmd {
        ExportCmd::Xyz(a) => {
            let out = a.out.clone().unwrap_or_else(|| a.run.join("configs.xyz"));
            let frames = export_xyz::export_xyz(&a.run, &a.tap, &out)?;
            println!("export xyz: {frames} frame(s) → {}", out.display());
        }
        ExportCmd::LammpsData(a) => {
            let out = a
                .out
                .clone()
                .unwrap_or_else(|| a.run.join(format!("tap_{}.data", a.tap)));
            let atoms = export_lammps_data::export_lammps_data(&a.run, a.tap, &out)?;
            println!(
                "export lammps-data: tap {}, {atoms} atoms → {}",
                a.tap,
                out.display()
            );
        }
    }
    Ok(())
}

pub(super) fn run_info(a: &InfoArgs) -> anyhow::Result<()> {
    let t = inspect::inspect(&a.path)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&t)?);
    } else {
        print!("{}", inspect::render(&t));
    }
    Ok(())
}
