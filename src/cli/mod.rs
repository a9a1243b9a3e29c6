//! Parts of the command-line front end that are not one command's handler: argument parsers for
//! the library's enums, and the benchmark plots.

pub mod animate;
pub mod bench;
pub mod plot;
pub mod render;
pub mod segment;
pub mod shard;

use beamseg::render::renderer::{ExactRoute, Mode};
use beamseg::render::stream::PngEncoding;
use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};

/// A parser for a library enum given its values, names and help lines: the library needs no clap.
fn named<T: Copy + Send + Sync + 'static>(
    all: &'static [T],
    name: fn(T) -> &'static str,
    summary: fn(T) -> &'static str,
) -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(all.iter().map(move |&v| PossibleValue::new(name(v)).help(summary(v))))
        // The possible-values parser accepts only the names listed, so the lookup cannot miss.
        .map(move |s| *all.iter().find(|&&v| name(v) == s).expect("a listed name"))
}

/// `--mode` / `--modes`.
pub fn mode_parser() -> impl TypedValueParser<Value = Mode> {
    named(&Mode::ALL, Mode::name, Mode::summary)
}

/// `--exact-route`.
pub fn exact_route_parser() -> impl TypedValueParser<Value = ExactRoute> {
    named(&ExactRoute::ALL, ExactRoute::name, ExactRoute::summary)
}

/// `render --png`.
pub fn png_encoding_parser() -> impl TypedValueParser<Value = PngEncoding> {
    named(&PngEncoding::ALL, PngEncoding::name, PngEncoding::summary)
}
