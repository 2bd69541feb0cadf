//! The one plotting module: every SVG quadcpg writes, hand-written (no fonts, no dependency), on
//! shared primitives: one XML escape ([`escape`], the terrain pictures' own), one axis mapping
//! ([`Axis`]) whose polylines carry `data-series` and their mapping so that a test can map points
//! back to the CSV beside them.
//! - [`chart`]: line charts, and a campaign's convergence (`objective.svg`);
//! - [`instance`]: one instance's run, from its trace ([`Sample`]s): N_Tr and the vertical force
//!   per leg (`ntr_force.svg`), the gait diagram (`gait.svg`), the terrain with the trunk's path;
//! - [`animation`]: the animated SVG of `simulate --animate`;
//! - [`recording`]: the MCAP recording of `simulate --record`, and the samples every instance
//!   output is drawn from ([`samples_of`]);
//! - [`csv_text`]: every CSV beside them, through the `csv` crate (one quoting rule);
//! - the envelope's curves are [`crate::experiments::envelope`]'s `svg`, on these primitives, and the basin's
//!   tornado chart (`sensitivity.svg`) is [`crate::experiments::sensitivity`]'s; the terrain's picture is
//!   [`terrains::svg`], whose escape this is.
//!
//! Plots take plain data (numbers, names), never the campaign's or an experiment's types, so that
//! nothing here imports what imports it.

pub mod animation;
pub mod chart;
pub mod csv_text;
pub mod instance;
pub mod recording;

pub use animation::{FRAME_S, animation_svg, frame_rows};
pub use chart::{Axis, Series, campaign_plot, line_chart, polyline, range, text};
pub use csv_text::Csv;
pub use engine::terrains::svg::escape;
pub use instance::{MAX_POINTS, PlotFile, Sample, plots, supporting, trace_csv, trace_header};
pub use recording::{samples_of, signals_message, write_mcap};
