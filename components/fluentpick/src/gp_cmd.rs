//! Placeholder until this subcommand is built.

#[derive(Debug, clap::Subcommand)]
pub enum GpCommand {}

pub fn run(cmd: GpCommand) -> anyhow::Result<()> {
    match cmd {}
}
