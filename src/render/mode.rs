//! The render modes: what each one does, its name on the command line, and what it costs.

use serde::Serialize;

/// What to render ([`Mode::summary`] is the `--mode` help).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Per-pixel compute ray tracer (ground truth).
    Reference,
    /// One representative ray per leaf region, flat colour (the paper).
    Flat,
    /// The leaf-id buffer in false colours with region boundaries.
    Regions,
    /// A few rays per piece (interior point and pulled vertices), colours interpolated.
    Interp,
    /// Every pixel shaded along its leaf's known path (no BVH search).
    Exact,
    /// `Exact`, plus n x n supersampling of pixels on region and shadow edges.
    ExactAa,
    /// Every pixel supersampled n x n by the reference tracer: ground truth of the AA modes.
    ReferenceAa,
}

impl Mode {
    /// The mode's name on the command line and in statistics.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Reference => "reference",
            Mode::Flat => "flat",
            Mode::Regions => "regions",
            Mode::Interp => "interp",
            Mode::Exact => "exact",
            Mode::ExactAa => "exact-aa",
            Mode::ReferenceAa => "reference-aa",
        }
    }

    /// Every mode, in order of increasing cost (roughly).
    pub const ALL: [Mode; 7] = [
        Mode::Regions,
        Mode::Flat,
        Mode::Interp,
        Mode::Exact,
        Mode::ExactAa,
        Mode::Reference,
        Mode::ReferenceAa,
    ];

    /// One line on what the mode does, for `--mode` help.
    pub fn summary(self) -> &'static str {
        match self {
            Mode::Reference => "Per-pixel compute ray tracer (ground truth)",
            Mode::Flat => "One representative ray per leaf region, flat colour (the paper)",
            Mode::Regions => "The leaf-id buffer in false colours with region boundaries",
            Mode::Interp => "A few rays per piece (interior point and pulled vertices), colours interpolated",
            Mode::Exact => "Every pixel shaded along its leaf's known path (no BVH search)",
            Mode::ExactAa => "`exact`, plus n x n supersampling of pixels on region and shadow edges",
            Mode::ReferenceAa => {
                "Every pixel supersampled n x n by the reference tracer: ground truth of the AA modes"
            }
        }
    }

    /// The mode named `name` (as printed by [`Mode::name`]).
    pub fn from_name(name: &str) -> Option<Mode> {
        Mode::ALL.into_iter().find(|m| m.name() == name)
    }

    /// Bytes per pixel of the mode's largest per-image GPU buffer (colours: 16; ids or packed
    /// colours: 4), for [`super::check_size`].
    pub fn bytes_per_pixel(self) -> u64 {
        match self {
            Mode::Flat | Mode::Regions => 4,
            _ => 16,
        }
    }

    /// Whether the mode works from the segmentation.
    pub fn is_segmented(self) -> bool {
        !matches!(self, Mode::Reference | Mode::ReferenceAa)
    }

    /// The mode whose image this one approximates: its ground truth.
    pub fn ground_truth(self) -> Mode {
        match self {
            Mode::ExactAa | Mode::ReferenceAa => Mode::ReferenceAa,
            _ => Mode::Reference,
        }
    }
}
