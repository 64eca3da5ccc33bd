//! One sample of a study: every varied parameter drawn from its distribution, with a random
//! stream of its own (seeded by the study's seed and the sample's index, so a sample is the
//! same whichever shard draws it).

use crate::config::parameters::{self, Slot};
use crate::config::{DistributionKind, ParameterDistribution, RigConfig};
use rand::SeedableRng;
use rand_distr::{Distribution, LogNormal, Normal, Uniform};
use rand_pcg::Pcg64;

/// Draws outside a parameter's bounds (or a config the validator refuses) are drawn again at
/// most this many times before the study stops with an error naming the parameter.
const MAX_REDRAWS: usize = 1000;

enum Shape {
    Normal(Normal<f64>),
    Uniform(Uniform<f64>),
    LogNormal(LogNormal<f64>),
}

/// A parameter ready to draw.
pub struct Varied {
    pub key: String,
    slot: Slot,
    shape: Shape,
    min: f64,
    max: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum DrawError {
    #[error("uncertainty.parameter {key}: {reason}")]
    Distribution { key: String, reason: String },
    #[error(
        "sample {index}: {redraws} draws in a row fell outside the bounds of {key} or gave a config the validator refuses ({rule}); narrow the distribution"
    )]
    NoValidDraw {
        index: u64,
        key: String,
        redraws: usize,
        rule: String,
    },
}

/// The study's parameters, in the order of `[[uncertainty.parameter]]`.
pub fn compile(config: &RigConfig) -> Result<Vec<Varied>, DrawError> {
    config
        .uncertainty
        .parameter
        .iter()
        .map(|p| compile_one(config, p))
        .collect()
}

fn compile_one(config: &RigConfig, p: &ParameterDistribution) -> Result<Varied, DrawError> {
    let fail = |reason: String| DrawError::Distribution {
        key: p.key.clone(),
        reason,
    };
    let parameter =
        parameters::find(&p.key).ok_or_else(|| fail("not a variable parameter".into()))?;
    let centre = p.mean.unwrap_or_else(|| (parameter.get)(config));
    let shape = match p.distribution {
        DistributionKind::Normal => Shape::Normal(
            Normal::new(centre, p.sd.unwrap_or(0.0)).map_err(|e| fail(e.to_string()))?,
        ),
        DistributionKind::LogNormal => Shape::LogNormal(
            LogNormal::new(centre.ln(), p.sigma_ln.unwrap_or(0.0))
                .map_err(|e| fail(e.to_string()))?,
        ),
        DistributionKind::Uniform => Shape::Uniform(
            Uniform::new_inclusive(p.min.unwrap_or(centre), p.max.unwrap_or(centre))
                .map_err(|e| fail(e.to_string()))?,
        ),
    };
    Ok(Varied {
        key: p.key.clone(),
        slot: parameter.slot,
        shape,
        min: p.min.unwrap_or(f64::NEG_INFINITY),
        max: p.max.unwrap_or(f64::INFINITY),
    })
}

/// The random stream of sample `index`: SplitMix64 of the seed and the index seeds a PCG.
fn stream(seed: u64, index: u64) -> Pcg64 {
    let mut z = seed ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    Pcg64::seed_from_u64(z ^ (z >> 31))
}

/// Sample `index`: the config with every varied parameter drawn, and the drawn values.
pub fn sample(
    base: &RigConfig,
    varied: &[Varied],
    seed: u64,
    index: u64,
) -> Result<(RigConfig, Vec<f64>), DrawError> {
    let mut rng = stream(seed, index);
    let mut last_rule = String::new();
    for _ in 0..MAX_REDRAWS {
        let mut config = base.clone();
        let mut values = Vec::with_capacity(varied.len());
        let mut inside = true;
        for v in varied {
            let x = match &v.shape {
                Shape::Normal(d) => d.sample(&mut rng),
                Shape::Uniform(d) => d.sample(&mut rng),
                Shape::LogNormal(d) => d.sample(&mut rng),
            };
            inside &= x >= v.min && x <= v.max;
            *(v.slot)(&mut config) = x;
            values.push(x);
        }
        if !inside {
            last_rule = "outside min..max".into();
            continue;
        }
        match crate::config::validate_values(&config) {
            Ok(()) => return Ok((config, values)),
            Err(v) => last_rule = format!("{} = {}: {}", v.key, v.value, v.rule),
        }
    }
    Err(DrawError::NoValidDraw {
        index,
        key: varied
            .iter()
            .map(|v| v.key.as_str())
            .collect::<Vec<_>>()
            .join(", "),
        redraws: MAX_REDRAWS,
        rule: last_rule,
    })
}
