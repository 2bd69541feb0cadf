//! An equivalent MuJoCo MJCF model, so anyone can cross-check quadcpg against MuJoCo.
//!
//! Joints come in the model's coordinate order (x, z, pitch, then hip and knee of LF, RF, LH, RH)
//! with the same signs and zero positions: hinge axes are −y for pitch and hips (counter-clockwise
//! in the x–z plane, nose up / foot forward) and +y for knees (flexion folds the shank backward),
//! so a state `q` carries over one to one (`qpos = q`, `qvel = qd`). Every body carries an
//! explicit `<inertial>` with quadcpg's mass, centre of mass and pitch inertia (the geoms only
//! collide and draw), so MuJoCo's mass matrix and bias forces are quadcpg's exactly; the
//! roll and yaw inertias, which the planar model never uses, are set to the pitch inertia.
//! MuJoCo's soft contacts are
//! not quadcpg's penalty contacts: `solref` is set to the same stiffness and damping per unit
//! mass of a foot's share of the robot, close but not identical.
//!
//! [`to_mjcf`] has exactly quadcpg's 11 joints, so that `qpos = q` (the command-line contract
//! of `quadcpg model --mjcf`); the passive ankle's couple is not in it (a comment says so when
//! the model has one). [`to_mjcf_with_ankle`] (`--mjcf-ankle`) adds the passive ankle
//! (`[ankle]`, when `heel + toe > 0`) as what quadcpg's couple stands for: a foot body on a
//! hinge `{leg}_ankle` at the round foot's centre (axis −y, so
//! positive turns the toe up; `stiffness` and `damping` from the model, rest at 0, the sole
//! perpendicular to the shank) with a box sole from `heel` behind to `toe` in front of the
//! ankle, its bottom level with the round foot's. quadcpg's foot is massless and has no
//! coordinate; MuJoCo needs a moving body to have mass, so the foot body gets a token 1 mg and a
//! 1e-6 kg·m² armature (its 10 g stay in the shank, as in quadcpg). MuJoCo then has four more
//! degrees of freedom, after each leg's knee; quadcpg's coordinates are found by joint name.

use crate::model::{LEG_NAMES, Model, ModelConsts, NLEGS};

/// The MJCF text of `model`, with quadcpg's 11 joints only (`qpos = q`).
pub fn to_mjcf(model: &Model) -> String {
    mjcf(model, false)
}

/// The MJCF text of `model` with its passive ankle as MuJoCo joints (one after each knee; the
/// same as [`to_mjcf`] for a model without an ankle).
pub fn to_mjcf_with_ankle(model: &Model) -> String {
    mjcf(model, true)
}

#[allow(clippy::needless_range_loop)]
fn mjcf(model: &Model, with_ankle: bool) -> String {
    let c = ModelConsts::from_model(model);
    let mut s = String::new();
    let f = |x: f32| format!("{x}");
    // MuJoCo's solref (timeconst, dampratio) for a spring k and damper b on a quarter of the mass.
    let m_foot = 0.25 * c.total_mass;
    let omega = (c.contact_stiffness / m_foot).sqrt();
    let timeconst = 1.0 / omega;
    let dampratio = c.contact_damping / (2.0 * (c.contact_stiffness * m_foot).sqrt());
    s += "<mujoco model=\"quadcpg_patrush\">\n";
    if crate::contact::has_ankle(&c) && !with_ankle {
        s += "  <!-- The passive ankle ([ankle]) is not in this export, so that qpos = q: quadcpg model --mjcf-ankle adds it as a spring hinge after each knee. -->\n";
    }
    // MJCF reads angles (joint ranges among them) in degrees unless told otherwise; every angle
    // here is in radians, as in quadcpg.
    s += "  <compiler angle=\"radian\"/>\n";
    s += &format!(
        "  <option timestep=\"{}\" integrator=\"implicitfast\" gravity=\"0 0 -{}\"/>\n",
        f(model.sim.dt),
        f(model.sim.gravity)
    );
    s += "  <default>\n    <geom contype=\"0\" conaffinity=\"0\"/>\n  </default>\n";
    s += "  <worldbody>\n";
    s += &format!(
        "    <geom name=\"floor\" type=\"plane\" size=\"50 1 0.1\" contype=\"1\" conaffinity=\"1\" friction=\"{} 0.005 0.0001\"/>\n",
        f(model.contact.friction)
    );
    s += "    <body name=\"trunk\" pos=\"0 0 0\">\n";
    s += "      <joint name=\"x\" type=\"slide\" axis=\"1 0 0\"/>\n";
    s += "      <joint name=\"z\" type=\"slide\" axis=\"0 0 1\"/>\n";
    s += "      <joint name=\"pitch\" type=\"hinge\" axis=\"0 -1 0\"/>\n";
    let inertial = |indent: &str, z: f32, mass: f32, inertia: f32| {
        format!(
            "{indent}<inertial pos=\"0 0 {}\" mass=\"{}\" diaginertia=\"{2:e} {2:e} {2:e}\"/>\n",
            f(z),
            f(mass),
            inertia.max(1e-9)
        )
    };
    s += &inertial("      ", 0.0, c.trunk_mass, c.trunk_inertia);
    s += &format!(
        "      <geom name=\"trunk\" type=\"box\" size=\"{} 0.12 {}\" mass=\"0\" contype=\"1\" conaffinity=\"0\"/>\n",
        f(c.trunk_half_length),
        f(c.trunk_half_height)
    );
    for i in 0..NLEGS {
        let name = LEG_NAMES[i];
        let y = if i % 2 == 0 { 0.12 } else { -0.12 };
        s += &format!(
            "      <body name=\"{name}_thigh\" pos=\"{} {} 0\">\n",
            f(c.hip_x[i]),
            f(y)
        );
        s += &format!(
            "        <joint name=\"{name}_hip\" type=\"hinge\" axis=\"0 -1 0\" damping=\"{}\" armature=\"{}\" limited=\"true\" range=\"{} {}\"/>\n",
            f(c.hip_damping),
            f(c.hip_armature),
            f(c.hip_min),
            f(c.hip_max)
        );
        s += &inertial("        ", -c.thigh_com, c.thigh_mass, c.thigh_inertia);
        s += &format!(
            "        <geom type=\"capsule\" fromto=\"0 0 0 0 0 -{}\" size=\"0.01\" mass=\"0\"/>\n",
            f(c.thigh_length)
        );
        s += &format!(
            "        <geom type=\"sphere\" pos=\"0 0 -{}\" size=\"{}\" mass=\"0\" contype=\"1\" conaffinity=\"0\"/>\n",
            f(c.thigh_length),
            f(c.knee_radius)
        );
        s += &format!(
            "        <body name=\"{name}_shank\" pos=\"0 0 -{}\">\n",
            f(c.thigh_length)
        );
        s += &format!(
            "          <joint name=\"{name}_knee\" type=\"hinge\" axis=\"0 1 0\" damping=\"{}\" armature=\"{}\" limited=\"true\" range=\"{} {}\"/>\n",
            f(c.knee_damping),
            f(c.knee_armature),
            f(c.knee_min),
            f(c.knee_max)
        );
        s += &inertial("          ", -c.shank_com, c.shank_mass, c.shank_inertia);
        s += &format!(
            "          <geom type=\"capsule\" fromto=\"0 0 0 0 0 -{}\" size=\"{}\" mass=\"0\"/>\n",
            f(c.shank_length),
            f(c.shank_radius)
        );
        s += &format!(
            "          <geom name=\"{name}_foot\" type=\"sphere\" pos=\"0 0 -{}\" size=\"{}\" mass=\"0\" contype=\"1\" conaffinity=\"0\" solref=\"{} {}\"/>\n",
            f(c.shank_length),
            f(c.foot_radius),
            f(timeconst),
            f(dampratio)
        );
        if with_ankle && crate::contact::has_ankle(&c) {
            s += &format!(
                "          <body name=\"{name}_foot\" pos=\"0 0 -{}\">\n",
                f(c.shank_length)
            );
            s += &format!(
                "            <joint name=\"{name}_ankle\" type=\"hinge\" axis=\"0 -1 0\" stiffness=\"{}\" damping=\"{}\" springref=\"0\" armature=\"1e-6\"/>\n",
                f(c.ankle_stiffness),
                f(c.ankle_damping)
            );
            s += "            <inertial pos=\"0 0 0\" mass=\"1e-6\" diaginertia=\"1e-12 1e-12 1e-12\"/>\n";
            let half_thickness = 0.002f32.min(0.5 * c.foot_radius);
            s += &format!(
                "            <geom name=\"{name}_sole\" type=\"box\" pos=\"{} 0 -{}\" size=\"{} 0.02 {}\" mass=\"0\" contype=\"1\" conaffinity=\"0\" solref=\"{} {}\"/>\n",
                f(0.5 * (c.toe_length - c.heel_length)),
                f(c.foot_radius - half_thickness),
                f(0.5 * (c.toe_length + c.heel_length)),
                f(half_thickness),
                f(timeconst),
                f(dampratio)
            );
            s += "          </body>\n";
        }
        s += "        </body>\n      </body>\n";
    }
    s += "    </body>\n  </worldbody>\n  <actuator>\n";
    for name in LEG_NAMES {
        s += &format!(
            "    <motor name=\"{name}_hip\" joint=\"{name}_hip\" ctrlrange=\"-{0} {0}\" ctrllimited=\"true\"/>\n",
            f(c.hip_torque_limit)
        );
    }
    for name in LEG_NAMES {
        s += &format!(
            "    <motor name=\"{name}_knee\" joint=\"{name}_knee\" ctrlrange=\"-{0} {0}\" ctrllimited=\"true\"/>\n",
            f(c.knee_torque_limit)
        );
    }
    s += "  </actuator>\n</mujoco>\n";
    s
}
