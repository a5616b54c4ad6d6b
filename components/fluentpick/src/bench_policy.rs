//! Placeholder until this benchmark is built.

#[derive(Debug, clap::Args)]
pub struct BenchPolicyArgs {}

pub fn run(_args: BenchPolicyArgs) -> anyhow::Result<()> {
    anyhow::bail!("not built yet")
}
