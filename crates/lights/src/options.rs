//! The two light-sampling settings: how a point on an emitting triangle is
//! sampled ([`LightSampling`]) and how a light is selected ([`LightSelection`]).

use std::fmt;
use std::str::FromStr;

/// How a point on an emissive triangle is sampled from a shading point.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum LightSampling {
    /// The seed's method: uniform by area, density 1/A (converted to solid
    /// angle by d²/|cos θ_y|).
    Area,
    /// Uniform over the spherical triangle the emitter subtends (Arvo 1995),
    /// warped by the receiver's cosine (pbrt-v4's bilinear warp); area
    /// sampling where the solid angle is too small or too large.
    #[default]
    SolidAngle,
}

/// How a light is selected.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum LightSelection {
    /// The seed's alias tables: object by power, then triangle by power.
    Power,
    /// A light BVH (Conty Estevez & Kulla 2018; pbrt-v4 `BVHLightSampler`):
    /// importance from power, distance and orientation to the shading point.
    #[default]
    Bvh,
}

impl LightSampling {
    /// Both values.
    pub const ALL: [LightSampling; 2] = [LightSampling::Area, LightSampling::SolidAngle];
    /// Lower-case name, as accepted by [`FromStr`].
    pub const fn name(self) -> &'static str {
        match self {
            LightSampling::Area => "area",
            LightSampling::SolidAngle => "solid-angle",
        }
    }
}

impl LightSelection {
    /// Both values.
    pub const ALL: [LightSelection; 2] = [LightSelection::Power, LightSelection::Bvh];
    /// Lower-case name, as accepted by [`FromStr`].
    pub const fn name(self) -> &'static str {
        match self {
            LightSelection::Power => "power",
            LightSelection::Bvh => "bvh",
        }
    }
}

impl fmt::Display for LightSampling {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for LightSelection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A light-sampling or light-selection name that is not one of the accepted ones.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseLightOptionError {
    /// The rejected text.
    pub text: String,
    /// What was expected, for the message.
    pub expected: &'static str,
}

impl fmt::Display for ParseLightOptionError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "unknown value {:?} (expected {})",
            self.text, self.expected
        )
    }
}

impl std::error::Error for ParseLightOptionError {}

impl FromStr for LightSampling {
    type Err = ParseLightOptionError;
    /// Case-insensitive; `solid_angle` and `solidangle` are accepted too.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().replace('_', "-").as_str() {
            "area" => Ok(LightSampling::Area),
            "solid-angle" | "solidangle" => Ok(LightSampling::SolidAngle),
            _ => Err(ParseLightOptionError {
                text: s.to_owned(),
                expected: "\"area\" or \"solid-angle\"",
            }),
        }
    }
}

impl FromStr for LightSelection {
    type Err = ParseLightOptionError;
    /// Case-insensitive.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.trim().to_ascii_lowercase().as_str() {
            "power" => Ok(LightSelection::Power),
            "bvh" => Ok(LightSelection::Bvh),
            _ => Err(ParseLightOptionError {
                text: s.to_owned(),
                expected: "\"power\" or \"bvh\"",
            }),
        }
    }
}

/// Both settings together (plain data, `Copy`): what the integrator passes
/// to every [`crate::LightSampler`] call.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct LightOptions {
    /// Point sampling on triangles.
    pub sampling: LightSampling,
    /// Light selection.
    pub selection: LightSelection,
}

impl LightOptions {
    /// The seed's method: area sampling, power selection.
    pub const SEED: LightOptions = LightOptions {
        sampling: LightSampling::Area,
        selection: LightSelection::Power,
    };
}
