//! The samples of a split: which household each is of, the households built from their own
//! generators, and each sample's episode and frames.

use super::{Generated, SAMPLES_PER_HOUSEHOLD, render, world};
use crate::world::{Episode, Household};
use chronograph_core::domain::record::SampleMedia;
use chronograph_core::domain::{Domain, Horizon, Sample, Split, Trace};
use rand::rngs::ChaCha8Rng;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;

pub(super) fn sub_rng(seed: u64, stream: u64, index: u64) -> ChaCha8Rng {
    // SplitMix64's finalizer over the three numbers: independent generators per use.
    let mut z = seed
        ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15)
        ^ index.wrapping_mul(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ChaCha8Rng::seed_from_u64(z ^ (z >> 31))
}

fn household_id(domain: Domain, n: usize) -> String {
    match domain {
        Domain::Human => format!("P{:02}-kitchen", n + 1),
        Domain::Robot => format!("robocasa-{:03}", n + 1),
    }
}

fn pick_horizon(rng: &mut ChaCha8Rng) -> Horizon {
    let x: f64 = rng.random();
    if x < 0.3 {
        Horizon::Atomic
    } else if x < 0.75 {
        Horizon::Short
    } else {
        Horizon::Long
    }
}

/// Generates the samples of one split, in parallel but deterministically.
pub(super) fn generate_split(
    seed: u64,
    split: Split,
    human: usize,
    robot: usize,
    first_household: &mut [usize; 2],
) -> Vec<Generated> {
    let specs = sample_specs(human, robot, first_household);
    let built = build_households(seed, &specs);
    specs
        .par_iter()
        .map(|&spec| generate_sample(seed, split, &built, spec))
        .collect()
}

/// Which sample of which household each sample of a split is, as `(domain, household, k)`:
/// `count` samples per domain spread over fresh households (numbered on from
/// `first_household`), ordered by domain, household and k.
fn sample_specs(
    human: usize,
    robot: usize,
    first_household: &mut [usize; 2],
) -> Vec<(Domain, usize, usize)> {
    let mut specs = Vec::new();
    for (domain, count) in [(Domain::Human, human), (Domain::Robot, robot)] {
        let d = usize::from(domain == Domain::Robot);
        let households = count.div_ceil(SAMPLES_PER_HOUSEHOLD).max(1);
        let base = first_household[d];
        first_household[d] += households;
        for i in 0..count {
            specs.push((domain, base + i % households, i / households));
        }
    }
    specs.sort_by_key(|&(d, h, k)| (d == Domain::Robot, h, k));
    specs
}

/// The households the specs name, each from its own generator.
fn build_households(seed: u64, specs: &[(Domain, usize, usize)]) -> Vec<Household> {
    let households: Vec<(Domain, usize)> = {
        let mut v: Vec<(Domain, usize)> = specs.iter().map(|&(d, h, _)| (d, h)).collect();
        v.dedup();
        v
    };
    households
        .par_iter()
        .map(|&(domain, h)| {
            let stream = if domain == Domain::Human { 1 } else { 2 };
            let mut rng = sub_rng(seed, stream, h as u64);
            world::household(household_id(domain, h), domain, &mut rng)
        })
        .collect()
}

/// Sample k of household h: its episode, drawn from its own generator, and its frames.
fn generate_sample(
    seed: u64,
    split: Split,
    built: &[Household],
    (domain, h, k): (Domain, usize, usize),
) -> Generated {
    let house = built
        .iter()
        .find(|x| x.domain == domain && x.id == household_id(domain, h))
        .unwrap_or(&built[0]);
    let stream = 10 + u64::from(domain == Domain::Robot);
    let mut rng = sub_rng(seed, stream, ((h as u64) << 16) | k as u64);
    let episode = draw_episode(house, &mut rng);
    let id = format!("{}/{}-{:04}", house.source, house.id, k + 1);
    let dir = format!("media/{}/{:04}", house.id, k + 1);
    let media: Vec<(String, Vec<u8>)> = episode
        .trace
        .states
        .iter()
        .enumerate()
        .map(|(i, s)| {
            (
                format!("{dir}/{i:03}.png"),
                render::frame(s, &episode.looks),
            )
        })
        .collect();
    let frames: Vec<String> = media.iter().map(|(p, _)| p.clone()).collect();
    Generated {
        sample: Sample {
            id,
            split,
            source: house.source.into(),
            domain,
            scene: house.id.clone(),
            goal: episode.goal.clone(),
            horizon: episode.horizon,
            media: Some(SampleMedia {
                video: None,
                fps: Some(4.0),
                frames: frames.clone(),
            }),
            graph: Some(episode.trace.clone()),
        },
        episode,
        frames,
        media,
    }
}

/// An episode of a household, of a drawn horizon; after every 40 failed attempts the horizon
/// steps down, so that a household that cannot give a long episode gives a shorter one.
fn draw_episode(house: &Household, rng: &mut ChaCha8Rng) -> Episode {
    let mut horizon = pick_horizon(rng);
    for attempt in 0..200 {
        if attempt % 40 == 39 {
            horizon = match horizon {
                Horizon::Long => Horizon::Short,
                _ => Horizon::Atomic,
            };
        }
        let extra = rng.random_range(0..=1);
        if let Some(e) = world::episode(house, horizon, extra, rng) {
            return e;
        }
    }
    // Every household can open or close something, so an atomic episode always exists.
    Episode {
        goal: String::new(),
        horizon: Horizon::Atomic,
        trace: Trace {
            states: vec![],
            actions: vec![],
        },
        looks: vec![],
    }
}
