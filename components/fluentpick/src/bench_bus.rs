//! Placeholder until this benchmark is built.

#[derive(Debug, clap::Args)]
pub struct BenchBusArgs {}

pub fn run(_args: BenchBusArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
