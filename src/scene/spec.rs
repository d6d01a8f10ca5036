//! Which scene? A [`SceneSpec`] names a preset with its parameters or an OBJ
//! file; it parses from the command line's SCENE word and from TOML.

use super::presets::{FurnaceParams, OfficeParams, PlatesParams};
use super::{SceneError, SceneErrorKind};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

/// A scene to load: a preset with its parameters, or an OBJ file.
///
/// Parses from a word (`cornell`, `furnace`, `plates`, `office`, with default
/// parameters, or a path ending in `.obj`). In TOML or JSON it is either that
/// word or a table tagged by `kind`, whose other keys are the preset's
/// parameters (missing ones take their defaults):
///
/// ```
/// use radiosity::scene::SceneSpec;
/// let a: SceneSpec = "office".parse().unwrap();
/// let b: SceneSpec = toml::from_str::<toml::Table>("s = { kind = \"office\", polygons = 5000 }")
///     .unwrap()["s"].clone().try_into().unwrap();
/// assert_eq!(a.name(), "office");
/// assert!(matches!(b, SceneSpec::Office(p) if p.polygons == 5000));
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[serde(try_from = "SpecRepr")]
pub enum SceneSpec {
    /// The published Cornell box ([`super::presets::cornell`]).
    Cornell,
    /// The furnace cube ([`super::presets::furnace`]).
    Furnace(FurnaceParams),
    /// Two opposed parallel squares ([`super::presets::plates`]).
    Plates(PlatesParams),
    /// The generated office ([`super::presets::office`]).
    Office(OfficeParams),
    /// An OBJ file (with its MTL library), loaded by [`super::obj::load`].
    Obj {
        /// The OBJ file's path.
        path: PathBuf,
    },
}

impl SceneSpec {
    /// The preset names the SCENE word accepts.
    pub const PRESETS: [&'static str; 4] = ["cornell", "furnace", "plates", "office"];

    /// The scene's name for reports: the preset's name, or the OBJ file's stem.
    pub fn name(&self) -> String {
        match self {
            SceneSpec::Cornell => "cornell".into(),
            SceneSpec::Furnace(_) => "furnace".into(),
            SceneSpec::Plates(_) => "plates".into(),
            SceneSpec::Office(_) => "office".into(),
            SceneSpec::Obj { path } => path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scene".into()),
        }
    }
}

impl FromStr for SceneSpec {
    type Err = SceneError;

    /// A preset name (default parameters) or a path whose name ends in `.obj`
    /// (any case).
    fn from_str(word: &str) -> Result<SceneSpec, SceneError> {
        Ok(match word {
            "cornell" => SceneSpec::Cornell,
            "furnace" => SceneSpec::Furnace(FurnaceParams::default()),
            "plates" => SceneSpec::Plates(PlatesParams::default()),
            "office" => SceneSpec::Office(OfficeParams::default()),
            w if w.to_ascii_lowercase().ends_with(".obj") => SceneSpec::Obj {
                path: PathBuf::from(w),
            },
            w => {
                return Err(SceneError::new(SceneErrorKind::UnknownScene {
                    word: w.to_string(),
                }));
            }
        })
    }
}

impl fmt::Display for SceneSpec {
    /// The SCENE word: the preset's name or the OBJ path.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SceneSpec::Obj { path } => write!(f, "{}", path.display()),
            other => write!(f, "{}", other.name()),
        }
    }
}

/// What serde reads: the word or the tagged table.
#[derive(Deserialize)]
#[serde(untagged)]
enum SpecRepr {
    Word(String),
    Table(Tagged),
}

#[derive(Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
enum Tagged {
    Cornell,
    Furnace(FurnaceParams),
    Plates(PlatesParams),
    Office(OfficeParams),
    Obj { path: PathBuf },
}

impl TryFrom<SpecRepr> for SceneSpec {
    type Error = SceneError;

    fn try_from(r: SpecRepr) -> Result<SceneSpec, SceneError> {
        Ok(match r {
            SpecRepr::Word(w) => w.parse()?,
            SpecRepr::Table(Tagged::Cornell) => SceneSpec::Cornell,
            SpecRepr::Table(Tagged::Furnace(p)) => SceneSpec::Furnace(p),
            SpecRepr::Table(Tagged::Plates(p)) => SceneSpec::Plates(p),
            SpecRepr::Table(Tagged::Office(p)) => SceneSpec::Office(p),
            SpecRepr::Table(Tagged::Obj { path }) => SceneSpec::Obj { path },
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Deserialize, Serialize)]
    struct Wrap {
        scene: SceneSpec,
    }

    #[test]
    fn words_and_tables_round_trip() {
        for spec in [
            SceneSpec::Cornell,
            SceneSpec::Furnace(FurnaceParams {
                reflectance: 0.3,
                ..Default::default()
            }),
            SceneSpec::Plates(PlatesParams::default()),
            SceneSpec::Office(OfficeParams {
                polygons: 10_000,
                seed: 3,
            }),
            SceneSpec::Obj {
                path: "a/b.obj".into(),
            },
        ] {
            let text = toml::to_string(&Wrap {
                scene: spec.clone(),
            })
            .unwrap();
            let back: Wrap = toml::from_str(&text).unwrap();
            assert_eq!(back.scene, spec, "{text}");
        }
        let w: Wrap = toml::from_str("scene = \"furnace\"").unwrap();
        assert_eq!(w.scene, SceneSpec::Furnace(FurnaceParams::default()));
        let w: Wrap = toml::from_str("scene = { kind = \"furnace\", reflectance = 0.9 }").unwrap();
        assert!(matches!(w.scene, SceneSpec::Furnace(p) if p.reflectance == 0.9 && p.side == 1.0));
        // A misspelt parameter is refused, not silently defaulted.
        assert!(toml::from_str::<Wrap>("scene = { kind = \"furnace\", rho = 0.9 }").is_err());
        assert!(toml::from_str::<Wrap>("scene = \"nope\"").is_err());
        assert_eq!("x/Box.OBJ".parse::<SceneSpec>().unwrap().name(), "Box");
    }
}
