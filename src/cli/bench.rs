//! `drillsim bench`: speed figures of the right-hand side and of whole runs.

pub fn run(_quick: bool) -> anyhow::Result<()> {
    anyhow::bail!("not yet")
}
