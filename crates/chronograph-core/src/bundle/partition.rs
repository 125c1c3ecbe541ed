//! The paper's split rule (docs/data.md § The split rule): the samples of one household or
//! set-up, the bundle's `scene`, are never in two splits, so that no eval household is seen in
//! training. `import` refuses a bundle that breaks it; the conformance bundles, which are
//! scoring vectors rather than a partitioned benchmark, break it on purpose and are imported
//! with `--allow-shared-scenes`. Pure: no I/O.

use super::FieldError;
use crate::domain::{Sample, Split};
use std::collections::BTreeMap;

/// How many sample ids an error names per split before it says how many more there are.
const NAMED: usize = 3;

/// One error per scene whose samples are in two splits or three, naming the samples of each
/// split, in the order of the scenes' first samples; `file` is where the samples were read
/// (`samples.jsonl`, or an `hf` folder's `data/samples/`). Samples without a scene are not
/// checked: nothing says which household they come from. Scenes are compared without their
/// leading and trailing white space, and one that is only white space is no scene.
pub fn shared_scenes(samples: &[Sample], file: &str) -> Vec<FieldError> {
    let mut scenes: Vec<(&str, BTreeMap<Split, Vec<&str>>)> = Vec::new();
    let mut index: BTreeMap<&str, usize> = BTreeMap::new();
    for s in samples.iter().filter(|s| !s.scene.trim().is_empty()) {
        let scene = s.scene.trim();
        let at = *index.entry(scene).or_insert_with(|| {
            scenes.push((scene, BTreeMap::new()));
            scenes.len() - 1
        });
        scenes[at].1.entry(s.split).or_default().push(&s.id);
    }
    scenes
        .into_iter()
        .filter(|(_, splits)| splits.len() > 1)
        .map(|(scene, splits)| {
            let parts: Vec<String> = splits
                .iter()
                .map(|(split, ids)| {
                    let mut named: Vec<String> =
                        ids.iter().take(NAMED).map(|id| format!("`{id}`")).collect();
                    if ids.len() > NAMED {
                        named.push(format!("{} more", ids.len() - NAMED));
                    }
                    format!("{split} ({})", named.join(", "))
                })
                .collect();
            FieldError::new(
                file,
                0,
                "scene",
                format!(
                    "scene `{scene}` has samples in {}: the splits are partitioned by household \
                     or set-up, so one scene's samples belong to one split \
                     (`import --allow-shared-scenes` imports such a bundle all the same)",
                    parts.join(" and ")
                ),
            )
        })
        .collect()
}

/// A sample of a stored version, for the split rule across versions: `(version, sample id,
/// split, scene)`.
pub type StoredScene = (String, String, Split, String);

/// One error per scene of `samples` that a stored version of the same benchmark has in another
/// split, naming the stored version and one of its samples there, and the bundle's samples:
/// the split rule holds for the benchmark, not only for one bundle, so that a new version
/// cannot put an old version's training household into eval (docs/data.md § The split rule).
pub fn shared_scenes_across(
    samples: &[Sample],
    stored: &[StoredScene],
    file: &str,
) -> Vec<FieldError> {
    let mut stored_by_scene: BTreeMap<&str, BTreeMap<Split, (&str, &str)>> = BTreeMap::new();
    for (version, id, split, scene) in stored {
        stored_by_scene
            .entry(scene.trim())
            .or_default()
            .entry(*split)
            .or_insert((version.as_str(), id.as_str()));
    }
    let mut errors = Vec::new();
    let mut seen: BTreeMap<(&str, Split), ()> = BTreeMap::new();
    for s in samples.iter().filter(|s| !s.scene.trim().is_empty()) {
        let scene = s.scene.trim();
        let Some(there) = stored_by_scene.get(scene) else {
            continue;
        };
        let Some((split, (version, id))) = there.iter().find(|(split, _)| **split != s.split)
        else {
            continue;
        };
        if seen.insert((scene, s.split), ()).is_some() {
            continue;
        }
        errors.push(FieldError::new(
            file,
            0,
            "scene",
            format!(
                "scene `{scene}` of sample `{}` ({}) is in {split} in stored version `{version}` \
                 (sample `{id}`): the split rule holds across the versions of a benchmark, so \
                 one scene's samples belong to one split (`import --allow-shared-scenes` \
                 imports such a bundle all the same)",
                s.id, s.split
            ),
        ));
    }
    errors
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::{Domain, Horizon};

    fn sample(id: &str, split: Split, scene: &str) -> Sample {
        Sample {
            id: id.into(),
            split,
            source: "s".into(),
            domain: Domain::Human,
            scene: scene.into(),
            goal: String::new(),
            horizon: Horizon::Short,
            media: None,
            graph: None,
        }
    }

    #[test]
    fn a_scene_in_two_splits_is_named_with_its_samples() {
        let samples = [
            sample("a1", Split::Sft, "P01-kitchen"),
            sample("b1", Split::Eval, "P02-kitchen"),
            sample("a2", Split::Eval, "P01-kitchen"),
            sample("a3", Split::Sft, "P01-kitchen"),
            sample("x", Split::Rl, ""),
            sample("y", Split::Eval, ""),
            sample("z", Split::Eval, "  "),
            sample("a4", Split::Rl, " P01-kitchen "),
        ];
        let errors = shared_scenes(&samples, "samples.jsonl");
        assert_eq!(errors.len(), 1, "{errors:?}");
        let text = errors[0].to_string();
        assert!(
            text.starts_with("samples.jsonl: scene: scene `P01-kitchen` has samples in sft (`a1`, `a3`) and rl (`a4`) and eval (`a2`)"),
            "{text}"
        );
    }

    #[test]
    fn long_lists_are_cut_and_counted() {
        let samples: Vec<Sample> = (0..6)
            .map(|i| sample(&format!("s{i}"), Split::ALL[i % 2], "h"))
            .collect();
        let text = shared_scenes(&samples, "samples.jsonl")[0].to_string();
        assert!(text.contains("(`s0`, `s2`, `s4`)"), "{text}");
        let many: Vec<Sample> = (0..5)
            .map(|i| sample(&format!("t{i}"), Split::Rl, "h"))
            .chain([sample("u", Split::Eval, "h")])
            .collect();
        let text = shared_scenes(&many, "samples.jsonl")[0].to_string();
        assert!(text.contains("rl (`t0`, `t1`, `t2`, 2 more)"), "{text}");
    }

    #[test]
    fn partitioned_samples_pass() {
        let samples = [
            sample("a", Split::Sft, "h1"),
            sample("b", Split::Sft, "h1"),
            sample("c", Split::Eval, "h2"),
        ];
        assert!(shared_scenes(&samples, "samples.jsonl").is_empty());
    }

    #[test]
    fn a_scene_in_another_split_of_a_stored_version_is_named() {
        let stored = vec![
            (
                "v1".to_string(),
                "a1".to_string(),
                Split::Sft,
                "kitchen".to_string(),
            ),
            (
                "v1".to_string(),
                "b1".to_string(),
                Split::Eval,
                "garage".to_string(),
            ),
        ];
        let samples = vec![
            sample("a2", Split::Eval, "kitchen"),
            sample("a3", Split::Eval, " kitchen "),
            sample("b2", Split::Eval, "garage"),
            sample("c1", Split::Sft, "attic"),
        ];
        let errors = shared_scenes_across(&samples, &stored, "samples.jsonl");
        assert_eq!(errors.len(), 1, "{errors:?}");
        let text = errors[0].to_string();
        assert!(
            text.contains("`kitchen`")
                && text.contains("`a2`")
                && text.contains("`v1`")
                && text.contains("`a1`"),
            "{text}"
        );
        assert!(shared_scenes_across(&samples, &[], "samples.jsonl").is_empty());
    }
}
