//! From a model to the step's constants: [`compile`] checks every field's range and the explicit
//! parts' numerical stability at `sim.dt` (which needs the model's own mass matrix, so it lives
//! here, above both `model` and `dynamics`), and returns the [`ModelConsts`] the stages read.
//! [`Model::validate`] and [`Model::from_toml_str`] are the same checks for callers that keep
//! the model.

use crate::dynamics::{
    hip_effective_inertia, knee_effective_inertia, smallest_contact_effective_mass,
};
use crate::model::{Model, ModelConsts, ModelError, STABILITY_LIMIT};

/// The model's constants, once every check holds: field ranges ([`Model::check_fields`]) and the
/// stability of the contact springs and end stops at `sim.dt`.
pub fn compile(model: &Model) -> Result<ModelConsts, ModelError> {
    model.check_fields()?;
    let consts = ModelConsts::from_model(model);
    check_stability(model, &consts)?;
    Ok(consts)
}

impl Model {
    /// Parses a TOML model (any field may be left out: it keeps its default) and validates it
    /// ([`compile`]'s checks).
    pub fn from_toml_str(text: &str) -> Result<Self, ModelError> {
        let model = Self::parse_toml(text)?;
        compile(&model)?;
        Ok(model)
    }

    /// Checks every value's range and the contact's numerical stability at `sim.dt`
    /// ([`compile`]).
    pub fn validate(&self) -> Result<(), ModelError> {
        compile(self).map(|_| ())
    }
}

/// The explicit parts of the step (contact springs and dampers, end stops, the ankle) are stable only
/// if they are stiff enough for `dt`. For a spring k and damper c acting on an effective mass m,
/// semi-implicit Euler is stable when `(k/m)·dt² + 2·(c/m)·dt < 4` and `(c/m)·dt < 2`; this check
/// demands `(k/m)·dt² + 2·(c/m)·dt < 2`, half the bound (a margin for postures lighter than the
/// nominal one), with m the smallest effective mass any contact point or knee presents along x
/// or z in the nominal standing posture (computed from the model's own mass matrix).
fn check_stability(model: &Model, consts: &ModelConsts) -> Result<(), ModelError> {
    let dt = model.sim.dt;
    let m = smallest_contact_effective_mass(consts);
    let ratio = |k: f32, c: f32, m: f32| (k / m) * dt * dt + 2.0 * (c / m) * dt;
    let normal = ratio(model.contact.stiffness, model.contact.damping, m);
    if normal >= STABILITY_LIMIT {
        return Err(ModelError::new(
            "contact.stiffness",
            format!(
                "stiffness {} N/m with damping {} N·s/m is unstable at sim.dt = {} s for the smallest contact effective mass {:.4} kg: need (k/m)·dt² + 2(c/m)·dt < {STABILITY_LIMIT}, got {:.2}; lower the stiffness, the damping or dt",
                model.contact.stiffness, model.contact.damping, dt, m, normal
            ),
        ));
    }
    let tangential = ratio(
        model.contact.tangential_stiffness,
        model.contact.tangential_damping,
        m,
    );
    if tangential >= STABILITY_LIMIT {
        return Err(ModelError::new(
            "contact.tangential_stiffness",
            format!(
                "stiffness {} N/m with damping {} N·s/m is unstable at sim.dt = {} s for the smallest contact effective mass {:.4} kg: need (k/m)·dt² + 2(c/m)·dt < {STABILITY_LIMIT}, got {:.2}",
                model.contact.tangential_stiffness,
                model.contact.tangential_damping,
                dt,
                m,
                tangential
            ),
        ));
    }
    for (field, limits, joint, inertia) in [
        (
            "hip_limits.stiffness",
            &model.hip_limits,
            "hip",
            hip_effective_inertia(consts),
        ),
        (
            "knee_limits.stiffness",
            &model.knee_limits,
            "knee",
            knee_effective_inertia(consts),
        ),
    ] {
        let r = ratio(limits.stiffness, limits.damping, inertia);
        if r >= STABILITY_LIMIT {
            return Err(ModelError::new(
                field,
                format!(
                    "end-stop stiffness {} N·m/rad with damping {} is unstable at sim.dt = {} s for the {joint}'s inertia {:.2e} kg·m² (got {:.2}, need < {STABILITY_LIMIT})",
                    limits.stiffness, limits.damping, dt, inertia, r
                ),
            ));
        }
    }
    // The ankle's spring-damper turns the shank about the ankle against at least the knee's
    // effective inertia (the shank's rotation relative to the thigh).
    let inertia = knee_effective_inertia(consts);
    let (k, c) = (model.ankle.stiffness, model.ankle.damping);
    let r = ratio(k, c, inertia);
    if crate::contact::has_ankle(consts) && r >= STABILITY_LIMIT {
        let field = if (k / inertia) * dt * dt > 2.0 * (c / inertia) * dt {
            "ankle.stiffness"
        } else {
            "ankle.damping"
        };
        return Err(ModelError::new(
            field,
            format!(
                "ankle stiffness {k} N·m/rad with damping {c} N·m·s/rad is unstable at sim.dt = {dt} s for the shank's inertia {inertia:.2e} kg·m² (got {r:.2}, need < {STABILITY_LIMIT}); lower them or dt"
            ),
        ));
    }
    Ok(())
}
