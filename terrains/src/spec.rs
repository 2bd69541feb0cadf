//! Parsing SPEC strings (`flat`, `slope:DEG`, `step:H`, `drop:H`, `bumps:H`, `rough:SEED:A`,
//! `course`,
//! `random:SEED[:DIFFICULTY]`, and compositions `A+B+...`) into profiles.

use std::str::FromStr;

use crate::error::TerrainError;
use crate::profile::{GOAL_MARGIN, PIECE_GAP, Piece, Profile, ProfileBuilder};
use crate::random::{DEFAULT_DIFFICULTY, random_name, random_pieces};

/// Largest |DEG| of `slope:DEG` (degrees).
pub const MAX_SLOPE_DEG: f32 = 30.0;
/// Largest H of `step:H` (m).
pub const MAX_STEP_HEIGHT: f32 = 0.15;
/// Largest H of `bumps:H` (m).
pub const MAX_BUMP_HEIGHT: f32 = 0.1;
/// Largest H of `drop:H` (m).
pub const MAX_DROP_HEIGHT: f32 = 0.15;
/// Largest A of `rough:SEED:A` (m).
pub const MAX_ROUGH_AMPLITUDE: f32 = 0.1;
/// Most pieces in one composition `A+B+...`.
pub const MAX_PIECES: usize = 64;
/// The valid SPEC forms, as error messages list them.
pub const SPEC_HELP: &str = "flat, slope:DEG, step:H, drop:H, bumps:H, rough:SEED:A, course, \
                             random:SEED[:DIFFICULTY], or pieces joined with '+' \
                             (e.g. slope:12+step:0.03)";

/// One '+'-separated part of a spec.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Part {
    Flat,
    Slope(f32),
    Step(f32),
    Bumps(f32),
    Drop(f32),
    Rough(u64, f32),
    Course,
    Random(u64, f32),
}

impl Part {
    fn canonical(&self) -> String {
        // `+ 0.0` turns -0 into 0.
        match *self {
            Part::Flat => "flat".into(),
            Part::Slope(d) => format!("slope:{}", d + 0.0),
            Part::Step(h) => format!("step:{h}"),
            Part::Bumps(h) => format!("bumps:{h}"),
            Part::Drop(h) => format!("drop:{h}"),
            Part::Rough(seed, a) => format!("rough:{seed}:{a}"),
            Part::Course => "course".into(),
            Part::Random(seed, d) => random_name(seed, d),
        }
    }

    fn pieces(&self) -> Vec<Piece> {
        match *self {
            Part::Flat => vec![Piece::Flat { length: PIECE_GAP }],
            Part::Slope(d) => vec![Piece::slope(d)],
            Part::Step(h) => vec![Piece::step(h)],
            Part::Bumps(h) => vec![Piece::bumps(h)],
            Part::Drop(h) => vec![Piece::drop(h)],
            Part::Rough(seed, a) => vec![Piece::rough(seed, a)],
            Part::Course => course_pieces(),
            Part::Random(seed, d) => random_pieces(seed, d),
        }
    }
}

/// The paper's Fig. 12 series (`course`), starting at x = 1.0: up 12° over 1.0 m, 0.5 m
/// plateau, down 12° over 1.0 m, 0.5 m flat, a 0.03 m block 0.3 m long, 0.5 m flat, 5 bumps of
/// 0.03 m (0.2 m wide, 0.15 m apart).
pub fn course_pieces() -> Vec<Piece> {
    vec![
        Piece::Slope {
            deg: 12.0,
            run: 1.0,
        },
        Piece::Flat { length: 0.5 },
        Piece::Slope {
            deg: -12.0,
            run: 1.0,
        },
        Piece::Flat { length: 0.5 },
        Piece::step(0.03),
        Piece::Flat { length: 0.5 },
        Piece::bumps(0.03),
    ]
}

fn finite(s: &str) -> Option<f32> {
    s.parse::<f32>().ok().filter(|v| v.is_finite())
}

/// Parse one part; `Err` holds the message (without the spec prefix).
fn parse_part(text: &str) -> Result<Part, String> {
    let mut fields = text.split(':').map(str::trim);
    let kind = fields.next().unwrap_or("").to_ascii_lowercase();
    let args: Vec<&str> = fields.collect();
    let one = |usage: &str| -> Result<&str, String> {
        match args.as_slice() {
            [a] => Ok(*a),
            [] => Err(format!("{kind} needs a parameter, e.g. {usage}")),
            _ => Err(format!("{kind} takes exactly one parameter, e.g. {usage}")),
        }
    };
    match kind.as_str() {
        "" => Err(format!("empty terrain; expected one of {SPEC_HELP}")),
        "flat" | "course" if !args.is_empty() => Err(format!("{kind} takes no parameter")),
        "flat" => Ok(Part::Flat),
        "course" => Ok(Part::Course),
        "slope" => {
            let deg = finite(one("slope:12")?)
                .ok_or("DEG must be a number of degrees, e.g. slope:12 (negative goes down)")?;
            if deg.abs() > MAX_SLOPE_DEG {
                return Err(format!(
                    "slope {deg} deg is outside [-{MAX_SLOPE_DEG}, {MAX_SLOPE_DEG}] deg"
                ));
            }
            Ok(Part::Slope(deg))
        }
        "step" => {
            let h = finite(one("step:0.03")?)
                .ok_or("H must be an obstacle height in m, e.g. step:0.03")?;
            if !(h > 0.0 && h <= MAX_STEP_HEIGHT) {
                return Err(format!(
                    "obstacle height {h} m is outside (0, {MAX_STEP_HEIGHT}] m"
                ));
            }
            Ok(Part::Step(h))
        }
        "bumps" => {
            let h = finite(one("bumps:0.03")?)
                .ok_or("H must be a bump height in m, e.g. bumps:0.03")?;
            if !(h > 0.0 && h <= MAX_BUMP_HEIGHT) {
                return Err(format!(
                    "bump height {h} m is outside (0, {MAX_BUMP_HEIGHT}] m"
                ));
            }
            Ok(Part::Bumps(h))
        }
        "drop" => {
            let h = finite(one("drop:0.05")?)
                .ok_or("H must be the depth of the step down in m, e.g. drop:0.05")?;
            if !(h > 0.0 && h <= MAX_DROP_HEIGHT) {
                return Err(format!(
                    "drop height {h} m is outside (0, {MAX_DROP_HEIGHT}] m"
                ));
            }
            Ok(Part::Drop(h))
        }
        "rough" => {
            let [seed, a] = args.as_slice() else {
                return Err("rough takes SEED and AMPLITUDE, e.g. rough:7:0.02".into());
            };
            let seed = seed.parse::<u64>().map_err(|_| {
                format!("SEED {seed:?} must be a non-negative integer (u64), e.g. rough:7:0.02")
            })?;
            let a = finite(a).ok_or("AMPLITUDE must be a height in m, e.g. rough:7:0.02")?;
            if !(a > 0.0 && a <= MAX_ROUGH_AMPLITUDE) {
                return Err(format!(
                    "rough amplitude {a} m is outside (0, {MAX_ROUGH_AMPLITUDE}] m"
                ));
            }
            Ok(Part::Rough(seed, a))
        }
        "random" => {
            let (seed, d) = match args.as_slice() {
                [s] => (*s, None),
                [s, d] => (*s, Some(*d)),
                [] => return Err("random needs a SEED, e.g. random:7 or random:7:0.5".into()),
                _ => {
                    return Err(
                        "random takes SEED and an optional DIFFICULTY, e.g. random:7:0.5".into(),
                    );
                }
            };
            let seed = seed.parse::<u64>().map_err(|_| {
                format!("SEED {seed:?} must be a non-negative integer (u64), e.g. random:7")
            })?;
            let d = match d {
                None => DEFAULT_DIFFICULTY,
                Some(d) => {
                    let d = finite(d)
                        .ok_or("DIFFICULTY must be a number in [0, 1], e.g. random:7:0.5")?;
                    if !(0.0..=1.0).contains(&d) {
                        return Err(format!("difficulty {d} is outside [0, 1]"));
                    }
                    d
                }
            };
            Ok(Part::Random(seed, d))
        }
        _ => Err(format!(
            "unknown terrain kind {kind:?}; expected one of {SPEC_HELP}"
        )),
    }
}

impl Profile {
    /// Build the terrain a SPEC string names (see the crate docs); its `name` is the canonical
    /// spec (pieces joined with '+', numbers in shortest form, `random` with its difficulty).
    pub fn from_spec(spec: &str) -> Result<Profile, TerrainError> {
        let trimmed = spec.trim();
        if trimmed.is_empty() {
            return Err(TerrainError::spec(
                spec,
                format!("empty; expected one of {SPEC_HELP}"),
            ));
        }
        let texts: Vec<&str> = trimmed.split('+').collect();
        if texts.len() > MAX_PIECES {
            return Err(TerrainError::spec(
                spec,
                format!("{} pieces; expected at most {MAX_PIECES}", texts.len()),
            ));
        }
        let mut parts = Vec::with_capacity(texts.len());
        for (i, text) in texts.iter().enumerate() {
            let part = parse_part(text).map_err(|m| {
                if texts.len() == 1 {
                    TerrainError::spec(spec, m)
                } else {
                    TerrainError::spec(spec, format!("piece {} {:?}: {m}", i + 1, text.trim()))
                }
            })?;
            parts.push(part);
        }
        let mut builder = ProfileBuilder::new();
        for (i, part) in parts.iter().enumerate() {
            if i > 0 {
                builder.push(&Piece::Flat { length: PIECE_GAP });
            }
            builder.extend(&part.pieces());
        }
        let name = parts
            .iter()
            .map(Part::canonical)
            .collect::<Vec<_>>()
            .join("+");
        let profile = builder.finish(name, GOAL_MARGIN);
        profile
            .validate()
            .map_err(|e| TerrainError::spec(spec, e.to_string()))?;
        Ok(profile)
    }

    /// Flat ground (`flat`, goal at x = 2.0).
    pub fn flat() -> Profile {
        let mut b = ProfileBuilder::new();
        b.push(&Piece::Flat { length: PIECE_GAP });
        b.finish("flat", GOAL_MARGIN)
    }
}

impl FromStr for Profile {
    type Err = TerrainError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Profile::from_spec(s)
    }
}
