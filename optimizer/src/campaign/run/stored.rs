//! How a campaign stores its robot and its gain tables: the model as a value that reads once
//! and writes back the text it was read from, and a gain table as `[[name, value], ...]`.

use engine::param::ParamId;
use engine::senses::SignalId;
use engine::{GainId, Gains, Model};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Mutex, PoisonError};

/// A full gain table as `(gain, value)` in table order (values as f64, exactly the f32 gains),
/// then its schedule's non-zero Δ as `(schedule.<gain>.<signal>, Δ)` and its blend's non-zero
/// words (`blend.<k>.gate.<input>`, `blend.<k>.shift.<gain>`); serialised as
/// `[[name, value], ...]`.
pub type GainTable = Vec<(ParamId, f64)>;

/// The table of `g`.
pub fn gain_table(g: &Gains) -> GainTable {
    let mut t: GainTable = g
        .values()
        .into_iter()
        .map(|(id, v)| (ParamId::Gain(id), f64::from(v)))
        .collect();
    for &id in GainId::ALL {
        for sig in SignalId::ALL {
            let d = g.schedule.get(id, sig);
            if d != 0.0 {
                t.push((ParamId::Schedule(id, sig), f64::from(d)));
            }
        }
    }
    for w in engine::schedule::blend_words(&g.blend) {
        t.push((ParamId::Blend(w), f64::from(w.get(g))));
    }
    t
}

/// The gains of a table: the defaults, with each listed gain and Δ set (a gain the table leaves
/// out, one added after it was written, keeps its default; a model value is not the table's and
/// is passed over).
pub fn gains_of(table: &GainTable) -> Gains {
    let mut g = Gains::default();
    for &(id, v) in table {
        match id {
            ParamId::Gain(id) => g.set(id, v as f32),
            ParamId::Schedule(id, sig) => g.schedule.set(id, sig, v as f32),
            ParamId::Blend(w) => w.set(&mut g, v as f32),
            ParamId::Model(_) => {}
        }
    }
    g
}

/// Model texts parsed by [`stored_model`] in this process (a test counts them: a worker parses
/// its campaign's model once, not once per work batch).
static MODELS_PARSED: AtomicUsize = AtomicUsize::new(0);

/// The last model text this process parsed, and its model: every work batch of a campaign
/// carries the same text, so a worker (a Ray actor) reads it once.
static LAST_PARSED: Mutex<Option<(String, Model)>> = Mutex::new(None);

/// How many model texts [`stored_model`] has parsed in this process.
pub fn models_parsed() -> usize {
    MODELS_PARSED.load(Ordering::Relaxed)
}

/// The one meaning of a stored model (a checkpoint's or a work batch's `model_toml`): the TOML,
/// or for a checkpoint that names none, [`Model::before_ankle`], the built-in model of the builds
/// that wrote such checkpoints. The text this process parsed last is not parsed again.
pub fn stored_model(model_toml: Option<&str>) -> Result<Model, engine::ModelError> {
    let Some(t) = model_toml else {
        return Ok(Model::before_ankle());
    };
    let mut last = LAST_PARSED.lock().unwrap_or_else(PoisonError::into_inner);
    if let Some((text, model)) = last.as_ref()
        && text == t
    {
        return Ok(model.clone());
    }
    MODELS_PARSED.fetch_add(1, Ordering::Relaxed);
    let model = Model::from_toml_str(t)?;
    *last = Some((t.to_string(), model.clone()));
    Ok(model)
}

/// A campaign's model, parsed once when it is made or read ([`stored_model`]), and written back
/// as the `model_toml` text it came from (so a checkpoint reads and writes back byte for byte).
/// A stored model that does not load is refused when it is read, naming its field.
#[derive(Clone, Debug, PartialEq)]
pub struct StoredModel {
    model: Model,
    toml: Option<String>,
}

impl StoredModel {
    /// `model`, stored as its TOML (every campaign since the passive ankle stores its model, the
    /// built-in one too, so that a later build's different default cannot change its robot).
    pub fn new(model: Model) -> Self {
        let toml = Some(model.to_toml_string());
        Self { model, toml }
    }

    /// The stored text: `model_toml` as read or written; parses it ([`stored_model`]).
    pub fn from_toml(toml: Option<String>) -> Result<Self, engine::ModelError> {
        Ok(Self {
            model: stored_model(toml.as_deref())?,
            toml,
        })
    }

    /// A checkpoint that names no model (null or left out): [`Model::before_ankle`].
    pub fn unstated() -> Self {
        Self::from_toml(None).expect("a stored model that names none is the built-in one")
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The stored text (None: a checkpoint of a build before the ankle on its built-in model).
    pub fn toml(&self) -> Option<&str> {
        self.toml.as_deref()
    }
}

impl Serialize for StoredModel {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.toml.serialize(s)
    }
}

impl<'de> Deserialize<'de> for StoredModel {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Self::from_toml(Option::<String>::deserialize(d)?)
            .map_err(|e| serde::de::Error::custom(format!("{}: {}", e.field, e.message)))
    }
}

/// A [`Gains`] written as its table, `[[name, value], ...]` in table order (the checkpoint's
/// form); reading it back refuses a name that is not a gain.
pub(crate) mod gains_as_table {
    use super::{GainTable, Gains, gain_table, gains_of};
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    pub fn serialize<S: Serializer>(g: &Gains, s: S) -> Result<S::Ok, S::Error> {
        gain_table(g).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Gains, D::Error> {
        // A name that is neither a gain nor a Δ is refused by `ParamId`'s own deserialisation.
        let t = GainTable::deserialize(d)?;
        if let Some((id, _)) = t.iter().find(|(id, _)| id.model().is_some()) {
            return Err(serde::de::Error::custom(format!(
                "{id} is a model value, not a gain of the table"
            )));
        }
        Ok(gains_of(&t))
    }
}
