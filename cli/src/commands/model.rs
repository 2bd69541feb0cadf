//! `quadcpg model`: the mechanical model's parameters, coordinate order and derived values; an
//! equivalent MJCF; or a TOML template.

use std::fmt::Write as _;

use engine::dynamics::smallest_contact_effective_mass;
use engine::model::COORDINATE_NAMES;
use engine::{Model, ModelConsts};
use serde::Serialize;

use crate::args::ModelArgs;
use crate::error::CliResult;
use crate::inputs::load_model;
use crate::output::{print_json, print_stdout};

/// Values derived from the model.
#[derive(Serialize)]
struct Derived {
    total_mass_kg: f32,
    leg_length_m: f32,
    standing_height_m: f32,
    leg_natural_period_s: f32,
    hip_reflected_inertia_kgm2: f32,
    knee_reflected_inertia_kgm2: f32,
    smallest_contact_effective_mass_kg: f32,
}

impl Derived {
    fn of(model: &Model) -> Self {
        let c = ModelConsts::from_model(model);
        Self {
            total_mass_kg: model.total_mass(),
            leg_length_m: model.leg_length(),
            standing_height_m: c.standing_height(),
            leg_natural_period_s: model.leg_natural_period(),
            hip_reflected_inertia_kgm2: c.hip_armature,
            knee_reflected_inertia_kgm2: c.knee_armature,
            smallest_contact_effective_mass_kg: smallest_contact_effective_mass(&c),
        }
    }
}

#[derive(Serialize)]
struct ModelOut<'a> {
    parameters: &'a Model,
    coordinates: &'a [&'a str],
    derived: Derived,
}

/// Runs `model`.
pub fn run(a: &ModelArgs) -> CliResult<()> {
    let model = load_model(a.model.as_deref(), None)?;
    if a.mjcf {
        return print_stdout(&engine::mjcf::to_mjcf(&model));
    }
    if a.mjcf_ankle {
        return print_stdout(&engine::mjcf::to_mjcf_with_ankle(&model));
    }
    if a.toml {
        let source = a
            .model
            .as_ref()
            .map_or("the built-in Patrush-I analogue".to_string(), |p| {
                p.display().to_string()
            });
        let text = format!(
            "# quadcpg model: {source}. SI units. Edit and pass with `--model FILE`;\n\
             # any field left out keeps its default.\n{}",
            model.to_toml_string()
        );
        return print_stdout(&text);
    }
    let derived = Derived::of(&model);
    if a.json {
        return print_json(&ModelOut {
            parameters: &model,
            coordinates: &COORDINATE_NAMES,
            derived,
        });
    }
    let mut t = String::new();
    let source = a
        .model
        .as_ref()
        .map_or("built-in Patrush-I analogue".to_string(), |p| {
            p.display().to_string()
        });
    let _ = writeln!(t, "model: {source}");
    let _ = writeln!(t, "coordinates: {}", COORDINATE_NAMES.join(", "));
    let _ = writeln!(
        t,
        "mass {:.3} kg (trunk {} kg, {:.3} kg per leg); trunk {} x {} m",
        derived.total_mass_kg,
        model.trunk.mass,
        model.leg.thigh_mass + model.leg.shank_mass + model.leg.foot_mass,
        model.trunk.length,
        model.trunk.height
    );
    let _ = writeln!(
        t,
        "leg length {:.3} m, standing height {:.3} m, leg natural swing period {:.3} s",
        derived.leg_length_m, derived.standing_height_m, derived.leg_natural_period_s
    );
    let _ = writeln!(
        t,
        "reflected rotor inertia: hip {:.3e} kg·m², knee {:.3e} kg·m²",
        derived.hip_reflected_inertia_kgm2, derived.knee_reflected_inertia_kgm2
    );
    let _ = writeln!(
        t,
        "contact: stiffness {} N/m, damping {} N·s/m, friction {}; smallest contact effective mass {:.4} kg",
        model.contact.stiffness,
        model.contact.damping,
        model.contact.friction,
        derived.smallest_contact_effective_mass_kg
    );
    let _ = writeln!(
        t,
        "sim: dt {} s, gravity {} m/s²; --json for every parameter, --toml for an editable template",
        model.sim.dt, model.sim.gravity
    );
    print_stdout(&t)
}
