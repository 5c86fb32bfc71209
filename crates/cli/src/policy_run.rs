//! `slung policy-run --policy FILE --obs OBS.npy --out ACT.npy`: the Rust runtime's actions
//! for given observations (used by the torch ↔ tract round-trip test).

use std::path::PathBuf;

use anyhow::{bail, Context, Result};
use npyz::WriterBuilder;
use slung_policy_runtime::Policy;

/// Arguments of `slung policy-run`.
#[derive(Debug, clap::Args)]
pub struct PolicyRunArgs {
    /// ONNX policy.
    #[arg(long)]
    policy: PathBuf,
    /// Observations: float32 .npy of shape (batch, obs_dim).
    #[arg(long)]
    obs: PathBuf,
    /// Where to write the actions: float32 .npy of shape (batch, act_dim).
    #[arg(long)]
    out: PathBuf,
}

/// Runs `slung policy-run`.
pub fn run(args: PolicyRunArgs) -> Result<()> {
    let policy = Policy::load(&args.policy)?;
    let bytes =
        std::fs::read(&args.obs).with_context(|| format!("reading {}", args.obs.display()))?;
    let npy = npyz::NpyFile::new(&bytes[..])
        .with_context(|| format!("{} is not a .npy file", args.obs.display()))?;
    let shape = npy.shape().to_vec();
    if shape.len() != 2 || shape[1] as usize != policy.obs_dim() {
        bail!(
            "{}: expected shape (batch, {}), got {:?}",
            args.obs.display(),
            policy.obs_dim(),
            shape
        );
    }
    let obs: Vec<f32> = npy
        .into_vec()
        .with_context(|| format!("{}: expected float32 data", args.obs.display()))?;
    let batch = shape[0] as usize;
    let mut actions = vec![0.0f32; batch * policy.act_dim()];
    policy.run(&obs, &mut actions)?;
    let mut buf = Vec::new();
    {
        let mut w = npyz::WriteOptions::<f32>::new()
            .default_dtype()
            .shape(&[batch as u64, policy.act_dim() as u64])
            .writer(&mut buf)
            .begin_nd()?;
        w.extend(actions.iter().copied())?;
        w.finish()?;
    }
    crate::write_atomic(&args.out, &buf)
}
