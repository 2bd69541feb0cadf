//! The terrains of a batch from one SPEC: one shared profile, or for a single seeded piece one
//! profile per instance: instance i on `random:(SEED+i):D`, or on `rough:(SEED+i):A`. The command
//! line's `--terrain` and the Python package's `terrain=` both read specs through it.

use crate::error::one_line;
use crate::pack::TerrainSet;
use crate::profile::Profile;

/// The terrains of a batch.
#[derive(Clone, Debug, PartialEq)]
pub struct BatchTerrains {
    /// The profiles, packed in this order.
    pub profiles: Vec<Profile>,
    /// Whether instance i walks profile i (else all walk profile 0).
    pub per_instance: bool,
}

/// `(KIND, SEED, the rest)` of a canonical `random:SEED:D` or `rough:SEED:A` name of one piece.
fn single_seeded(name: &str) -> Option<(&str, u64, &str)> {
    if name.contains('+') {
        return None;
    }
    let (kind, rest) = name.split_once(':')?;
    if kind != "random" && kind != "rough" {
        return None;
    }
    let (seed, d) = rest.split_once(':')?;
    Some((kind, seed.parse().ok()?, d))
}

impl BatchTerrains {
    /// The terrains of `n` instances from `spec`; the error is one line (without the flag).
    pub fn from_spec(spec: &str, n: usize) -> Result<Self, String> {
        let first = Profile::from_spec(spec).map_err(|e| e.to_string())?;
        let Some((kind, seed, d)) = single_seeded(&first.name).filter(|_| n > 1) else {
            return Ok(Self {
                profiles: vec![first],
                per_instance: false,
            });
        };
        let (kind, d) = (kind.to_string(), d.to_string());
        let mut profiles = Vec::with_capacity(n);
        profiles.push(first);
        for i in 1..n {
            // The spec as given may hold line breaks that its parser trims: never echo them.
            let s = seed.checked_add(i as u64).ok_or_else(|| {
                one_line(format!(
                    "{spec}: SEED {seed} + instance index {i} overflows a u64; use a smaller SEED"
                ))
            })?;
            let p = Profile::from_spec(&format!("{kind}:{s}:{d}"))
                .map_err(|e| one_line(format!("{spec}: instance {i}: {e}")))?;
            profiles.push(p);
        }
        Ok(Self {
            profiles,
            per_instance: true,
        })
    }

    /// Index of instance `i`'s profile.
    pub fn index_of(&self, i: usize) -> usize {
        if self.per_instance { i } else { 0 }
    }

    /// The canonical spec of instance 0's terrain (the one given).
    pub fn name(&self) -> &str {
        &self.profiles[0].name
    }

    /// The packed set for the engine.
    pub fn pack(&self) -> TerrainSet {
        TerrainSet::pack(&self.profiles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_seed_that_overflows_is_refused_on_one_line_even_from_a_spec_with_line_breaks() {
        // Found by the fuzzer: the spec's parser trims a leading newline, the message echoed it.
        let spec = "\nrough:18446744073709551615:0.02\r";
        let Err(e) = BatchTerrains::from_spec(spec, 2) else {
            panic!("a seed that overflows is refused")
        };
        assert!(e.contains("overflows a u64"), "{e}");
        assert!(!e.contains(['\n', '\r']), "{e:?}");
        assert!(BatchTerrains::from_spec("rough:18446744073709551614:0.02", 2).is_ok());
    }
}
