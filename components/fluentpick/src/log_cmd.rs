//! Placeholder until this subcommand is built.

#[derive(Debug, clap::Subcommand)]
pub enum LogCommand {}

pub fn run(cmd: LogCommand) -> anyhow::Result<()> {
    match cmd {}
}
