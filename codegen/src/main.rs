//! `codegen BUNDLE --out FILE.rs [--c-header FILE.h] [--name NAME] [--check]`:
//! writes a bundle's model as Rust (and C) source.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Parser;
use model_bundle::OwnedBundle;

/// Writes a model bundle as `pub static` Rust arrays and a `pub static MODEL`.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// The bundle file (`.mfnl`).
    bundle: PathBuf,
    /// The Rust file to write.
    #[arg(long)]
    out: PathBuf,
    /// Also write a C header with the same arrays.
    #[arg(long)]
    c_header: Option<PathBuf>,
    /// Prefix every item with `NAME_` (`NAME_MODEL`, …).
    #[arg(long)]
    name: Option<String>,
    /// Write nothing; fail if a file differs from what would be written.
    #[arg(long)]
    check: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    let bundle = OwnedBundle::read(&args.bundle)?;
    let mut options = codegen::Options::new(command_line(&args));
    if let Some(name) = &args.name {
        options = options.with_name(name)?;
    }
    let view = bundle.view();
    emit(&args.out, &codegen::rust_source(&view, &options), args.check)?;
    if let Some(header) = &args.c_header {
        emit(header, &codegen::c_header(&view, &options), args.check)?;
    }
    Ok(())
}

/// The command that reproduces the output, for the header line: the
/// arguments as given, in a fixed order, without `--check`.
fn command_line(args: &Args) -> String {
    let mut line = format!("codegen {} --out {}", slashed(&args.bundle), slashed(&args.out));
    if let Some(header) = &args.c_header {
        line += &format!(" --c-header {}", slashed(header));
    }
    if let Some(name) = &args.name {
        line += &format!(" --name {name}");
    }
    line
}

fn slashed(path: &Path) -> String {
    path.display().to_string().replace('\\', "/")
}

fn emit(path: &Path, source: &str, check: bool) -> Result<()> {
    if !check {
        return std::fs::write(path, source).with_context(|| format!("writing {}", path.display()));
    }
    let current = std::fs::read_to_string(path).unwrap_or_default();
    if current != source {
        bail!("stale: {} differs from its bundle's generated source", path.display());
    }
    Ok(())
}
