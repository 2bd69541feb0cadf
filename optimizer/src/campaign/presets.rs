//! The embedded campaigns (`quadcpg optimize --preset NAME`): the default (the frontier with a
//! gain schedule, searched again from the shipped preview table), its first round (from the best
//! fixed table), the fixed-table frontier, a longer frontier
//! run that `docs/src/results/frontier.md` comes from, the frontier with the hip motor
//! co-designed, the adaptive and preview schedules from Table 1, and the paper's.

use crate::error::FieldError;

/// One embedded campaign file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Preset {
    /// Its name on the command line.
    pub name: &'static str,
    /// One line: what it is for.
    pub summary: &'static str,
    /// The campaign file, every field commented.
    pub text: &'static str,
}

/// Every embedded campaign; the first is the default of `quadcpg optimize`.
pub const PRESETS: &[Preset] = &[
    Preset {
        name: "frontier-preview-round2",
        summary: "the default: the frontier's 19 values and 20 Δ of a gain schedule on the sensed pitch, stumbles, load shift and the ground ahead, each within ±10% of the shipped preview table (docs/preview-best.toml) (about 1.5 min on 2 cores)",
        text: include_str!("presets/frontier_preview_round2.toml"),
    },
    Preset {
        name: "frontier-preview-face",
        summary: "a third round with the face ahead: the default's 39 values within ±10% of its table (docs/preview-round2.toml) and 5 Δ on the preview's face, a step's rise and not a slope's: docs/reach-best.toml, the one file at every reach target (about 1.5 min)",
        text: include_str!("presets/frontier_preview_face.toml"),
    },
    Preset {
        name: "frontier-preview-from-best",
        summary: "the first round: the frontier's 19 values within ±10% of the best fixed table (docs/frontier-best.toml) and 20 Δ of a gain schedule from zero (the default before the second round; about 4 min)",
        text: include_str!("presets/frontier_preview_from_best.toml"),
    },
    Preset {
        name: "frontier",
        summary: "one fixed table: 19 controller values on terrains and pushes well past Table 1's reach (the default before the schedule; about 2 min on 2 cores)",
        text: include_str!("presets/frontier.toml"),
    },
    Preset {
        name: "frontier-long",
        summary: "the frontier with 4x the search, a larger selection and a finer envelope: docs/src/results/frontier.md (about 6 min)",
        text: include_str!("presets/frontier_long.toml"),
    },
    Preset {
        name: "frontier-hip",
        summary: "the frontier with the hip motor's torque limit co-designed in [2, 6] N·m: a table for a stronger robot, with its model (about 2 min)",
        text: include_str!("presets/frontier_hip.toml"),
    },
    Preset {
        name: "frontier-adaptive",
        summary: "the frontier with a gain schedule: 12 Δ that move the gains with the sensed pitch, stumbles and load shift (about 3 min)",
        text: include_str!("presets/frontier_adaptive.toml"),
    },
    Preset {
        name: "frontier-preview",
        summary: "frontier-adaptive and 8 Δ more on the terrain preview: the ground's rise and roughness ahead of the fore feet (about 4 min)",
        text: include_str!("presets/frontier_preview.toml"),
    },
    Preset {
        name: "paper",
        summary: "the paper's terrains up to Table 1's reach, 7 reflex and output gains (the default before the frontier; about 40 s)",
        text: include_str!("presets/paper.toml"),
    },
];

/// The name of the default preset.
pub const DEFAULT_PRESET: &str = "frontier-preview-round2";

/// The preset called `name`; the error lists every name.
pub fn preset(name: &str) -> Result<&'static Preset, FieldError> {
    PRESETS.iter().find(|p| p.name == name).ok_or_else(|| {
        FieldError::new(
            "--preset",
            format!(
                "{name:?}: no such embedded campaign; expected one of {}",
                names().join(", ")
            ),
        )
    })
}

/// Every preset's name, the default first.
pub fn names() -> Vec<&'static str> {
    PRESETS.iter().map(|p| p.name).collect()
}

/// The presets as lines of `name  summary` (for `--list-presets`).
pub fn listing() -> String {
    let w = PRESETS.iter().map(|p| p.name.len()).max().unwrap_or(0);
    PRESETS
        .iter()
        .map(|p| format!("{:w$}  {}\n", p.name, p.summary))
        .collect()
}

mod reference;
pub use reference::reference_markdown;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::campaign::file::Campaign;

    #[test]
    fn every_preset_loads_and_reads_back_to_itself() {
        for p in PRESETS {
            let c = Campaign::from_toml(p.text).unwrap_or_else(|e| panic!("{}: {e}", p.name));
            assert_eq!(Campaign::from_toml(&c.to_toml()).unwrap(), c, "{}", p.name);
        }
        assert_eq!(PRESETS[0].name, DEFAULT_PRESET);
    }

    #[test]
    fn the_paper_preset_is_every_fields_default() {
        let c = Campaign::from_toml(preset("paper").unwrap().text).unwrap();
        assert_eq!(c, Campaign::default());
    }

    #[test]
    fn the_hip_preset_is_the_frontier_with_the_hip_motors_torque_limit_searched_from_the_models_value()
     {
        let load = |n| Campaign::from_toml(preset(n).unwrap().text).unwrap();
        let (frontier, mut hip) = (load("frontier"), load("frontier-hip"));
        let bound = hip.search.bounds.remove("model.hip_motor.torque_limit");
        let limit = f64::from(engine::Model::default().hip_motor.torque_limit);
        assert_eq!(
            bound.map(|b| b[0]),
            Some(limit),
            "the search starts at the model's 2 N·m"
        );
        assert!(bound.unwrap()[1] >= 3.0 * limit, "{bound:?}");
        hip.name = frontier.name.clone();
        assert_eq!(hip, frontier, "everything else is the default campaign's");
    }

    #[test]
    fn the_adaptive_preset_is_the_frontier_with_a_schedule_that_starts_at_zero() {
        let load = |n| Campaign::from_toml(preset(n).unwrap().text).unwrap();
        let (frontier, mut adaptive) = (load("frontier"), load("frontier-adaptive"));
        let schedule: Vec<String> = adaptive
            .search
            .bounds
            .keys()
            .filter(|k| k.starts_with("schedule."))
            .cloned()
            .collect();
        assert_eq!(schedule.len(), 12);
        for k in &schedule {
            let [lo, hi] = adaptive.search.bounds.remove(k).unwrap();
            assert_eq!(
                lo, -hi,
                "{k}: symmetric, so that Table 1's start is the zero schedule"
            );
        }
        adaptive.name = frontier.name.clone();
        assert_eq!(
            adaptive, frontier,
            "everything else is the default campaign's"
        );
    }

    #[test]
    fn the_preview_preset_is_the_adaptive_one_with_preview_deltas_within_their_limits() {
        let load = |n| Campaign::from_toml(preset(n).unwrap().text).unwrap();
        let (adaptive, mut preview) = (load("frontier-adaptive"), load("frontier-preview"));
        let added: Vec<String> = preview
            .search
            .bounds
            .keys()
            .filter(|k| k.contains(".preview_"))
            .cloned()
            .collect();
        assert_eq!(added.len(), 8);
        for k in &added {
            let [lo, hi] = preview.search.bounds.remove(k).unwrap();
            assert_eq!(lo, -hi, "{k}: symmetric");
            let id = engine::param::ParamId::parse(k).unwrap();
            let engine::param::ParamId::Schedule(g, s) = id else {
                panic!("{k} is not a Δ")
            };
            let limit = f64::from(engine::schedule::delta_limit(g, s));
            assert!(hi > 0.0 && hi <= limit, "{k}: {hi} against {limit}");
        }
        preview.name = adaptive.name.clone();
        assert_eq!(
            preview, adaptive,
            "everything else is the adaptive preset's"
        );
    }

    #[test]
    fn the_preview_from_best_preset_narrows_every_gain_about_the_fixed_best_table() {
        let load = |n| Campaign::from_toml(preset(n).unwrap().text).unwrap();
        let (preview, mut from_best) =
            (load("frontier-preview"), load("frontier-preview-from-best"));
        let best =
            engine::Gains::parse(include_str!("../../../docs/frontier-best.toml"), false).unwrap();
        for (k, [lo, hi]) in preview.search.bounds.iter() {
            let [nlo, nhi] = from_best.search.bounds[k];
            let engine::param::ParamId::Gain(g) = engine::param::ParamId::parse(k).unwrap() else {
                assert_eq!([nlo, nhi], [*lo, *hi], "{k}: a Δ keeps its bounds");
                continue;
            };
            let v = f64::from(best.get(g));
            let w = 0.1 * (hi - lo) + 1e-9;
            assert!(
                *lo <= nlo && nhi <= *hi && nlo <= v + 1e-6 && v - 1e-6 <= nhi,
                "{k}: [{nlo}, {nhi}] within [{lo}, {hi}] about {v}"
            );
            assert!(nhi - nlo <= 2.0 * w, "{k}: at most ±10% of the range");
        }
        assert_eq!(
            from_best.search.start,
            crate::campaign::file::StartPoint::Center
        );
        from_best.search.bounds = preview.search.bounds.clone();
        from_best.search.start = preview.search.start;
        from_best.name = preview.name.clone();
        assert_eq!(from_best, preview, "everything else is frontier-preview's");
    }

    /// Every bound of `preview` narrowed in `narrowed` to ±10% of its range about `table`'s value
    /// (cut where it meets the bound), the search starting at the table.
    fn assert_narrowed_about(preview: &Campaign, narrowed: &Campaign, table: &engine::Gains) {
        use engine::param::ParamId;
        for (k, [lo, hi]) in preview.search.bounds.iter() {
            let [nlo, nhi] = narrowed.search.bounds[k];
            let v = match ParamId::parse(k).unwrap() {
                ParamId::Gain(g) => f64::from(table.get(g)),
                ParamId::Schedule(g, s) => f64::from(table.schedule.get(g, s)),
                other => panic!("{k}: {other:?} is not searched by frontier-preview"),
            };
            let w = 0.1 * (hi - lo) + 1e-9;
            assert!(
                *lo <= nlo && nhi <= *hi && nlo <= v + 1e-6 && v - 1e-6 <= nhi,
                "{k}: [{nlo}, {nhi}] within [{lo}, {hi}] about {v}"
            );
            assert!(nhi - nlo <= 2.0 * w, "{k}: at most ±10% of the range");
            // (A box that meets its bound is cut there, at 1% of the range at least.)
            assert!(
                nlo == *lo || nhi == *hi || ((nlo + nhi) / 2.0 - v).abs() < 1e-6 * (1.0 + v.abs()),
                "{k}: the search starts at the table's value {v}"
            );
        }
        assert_eq!(
            narrowed.search.start,
            crate::campaign::file::StartPoint::Center
        );
    }

    #[test]
    fn the_round2_preset_narrows_every_value_and_delta_about_the_preview_table() {
        let load = |n| Campaign::from_toml(preset(n).unwrap().text).unwrap();
        let (preview, mut round2) = (load("frontier-preview"), load("frontier-preview-round2"));
        let table =
            engine::Gains::parse(include_str!("../../../docs/preview-best.toml"), false).unwrap();
        assert_narrowed_about(&preview, &round2, &table);
        round2.search.bounds = preview.search.bounds.clone();
        round2.search.start = preview.search.start;
        round2.name = preview.name.clone();
        assert_eq!(round2, preview, "everything else is frontier-preview's");
    }

    #[test]
    fn the_face_preset_narrows_every_value_and_delta_about_the_round2_table_and_adds_the_face() {
        use engine::param::ParamId;
        use engine::senses::SignalId;
        let load = |n| Campaign::from_toml(preset(n).unwrap().text).unwrap();
        let (preview, mut face) = (load("frontier-preview"), load("frontier-preview-face"));
        let table =
            engine::Gains::parse(include_str!("../../../docs/preview-round2.toml"), false).unwrap();
        assert_narrowed_about(&preview, &face, &table);
        // The face's Δ: each on a gain the rise moves, from 0, within half of the rise's range.
        let faces: Vec<_> = face
            .search
            .bounds
            .iter()
            .filter(|(k, _)| !preview.search.bounds.contains_key(*k))
            .collect();
        assert_eq!(faces.len(), 5, "{faces:?}");
        for (k, [lo, hi]) in faces {
            let ParamId::Schedule(g, SignalId::PreviewFace) = ParamId::parse(k).unwrap() else {
                panic!("{k}: not a Δ on preview_face");
            };
            let rise = format!("schedule.{}.preview_rise", g.name());
            let [rlo, rhi] = preview.search.bounds[&rise];
            assert_eq!((*lo, *hi), (rlo / 2.0, rhi / 2.0), "{k} against {rise}");
        }
        face.search.bounds = preview.search.bounds.clone();
        face.search.start = preview.search.start;
        face.name = preview.name.clone();
        assert_eq!(face, preview, "everything else is frontier-preview's");
    }

    #[test]
    fn an_unknown_preset_is_refused_with_the_names() {
        let e = preset("frontier_long").unwrap_err();
        assert_eq!(e.field, "--preset");
        for n in names() {
            assert!(e.message.contains(n), "{}", e.message);
        }
    }
}
