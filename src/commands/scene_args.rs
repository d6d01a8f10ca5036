//! The SCENE argument and the preset parameters, shared by every subcommand
//! (`#[command(flatten)] scene: SceneArgs`).

use anyhow::{Context, bail};
use clap::Args;
use radiosity::scene::{self, Scene, SceneSpec, SceneWarning, SceneWarningKind, presets};

/// Which scene to work on: a preset with its parameters, or an OBJ file.
#[derive(Debug, Clone, Args)]
pub struct SceneArgs {
    /// A preset (cornell, furnace, plates, office) or a path to an .obj file
    /// (its .mtl next to it) (default: cornell).
    #[arg(value_name = "SCENE", default_value = "cornell")]
    pub scene: String,
    /// furnace: reflectance ρ of every face, every channel, in [0, 1) (default: 0.5).
    #[arg(long, value_name = "RHO")]
    pub rho: Option<f64>,
    /// furnace: emitted radiance Le of every face, W·sr⁻¹·m⁻² (default: 1).
    #[arg(long, value_name = "LE")]
    pub le: Option<f64>,
    /// furnace: edge length of the cube; plates: edge length of the squares (default: 1).
    #[arg(long, value_name = "LENGTH")]
    pub side: Option<f64>,
    /// plates: distance between the squares (default: 1).
    #[arg(long, value_name = "LENGTH")]
    pub distance: Option<f64>,
    /// office: requested number of input polygons, 100 to 10⁷ (default: 1000).
    #[arg(long, value_name = "N")]
    pub polygons: Option<usize>,
    /// office: seed of the chairs' placement (default: 0).
    #[arg(long, value_name = "SEED")]
    pub scene_seed: Option<u64>,
    /// Keep the input patches as they are: do not split them along the
    /// outlines of near parallel faces (a cabinet's back close to a wall).
    #[arg(long)]
    pub keep_patches: bool,
}

impl SceneArgs {
    /// The scene these arguments name, with the preset parameters applied.
    /// An option given for a preset that does not take it is an error.
    pub fn spec(&self) -> anyhow::Result<SceneSpec> {
        let mut spec: SceneSpec = self.scene.parse()?;
        let given = [
            ("--rho", self.rho.is_some(), "furnace"),
            ("--le", self.le.is_some(), "furnace"),
            ("--side", self.side.is_some(), "furnace, plates"),
            ("--distance", self.distance.is_some(), "plates"),
            ("--polygons", self.polygons.is_some(), "office"),
            ("--scene-seed", self.scene_seed.is_some(), "office"),
        ];
        let name = spec.name();
        let preset = if matches!(spec, SceneSpec::Obj { .. }) {
            "an OBJ file"
        } else {
            name.as_str()
        };
        for (flag, is_given, applies) in given {
            if is_given && !applies.split(", ").any(|a| a == preset) {
                bail!("{flag} applies to the {applies} preset only, not to {preset}");
            }
        }
        match &mut spec {
            SceneSpec::Furnace(p) => {
                let d = presets::FurnaceParams::default();
                p.reflectance = self.rho.unwrap_or(d.reflectance);
                p.emission = self.le.unwrap_or(d.emission);
                p.side = self.side.unwrap_or(d.side);
            }
            SceneSpec::Plates(p) => {
                let d = presets::PlatesParams::default();
                p.side = self.side.unwrap_or(d.side);
                p.distance = self.distance.unwrap_or(d.distance);
            }
            SceneSpec::Office(p) => {
                let d = presets::OfficeParams::default();
                p.polygons = self.polygons.unwrap_or(d.polygons);
                p.seed = self.scene_seed.unwrap_or(d.seed);
            }
            SceneSpec::Cornell | SceneSpec::Obj { .. } => {}
        }
        Ok(spec)
    }

    /// Loads and validates the scene, printing each warning to stderr as
    /// `warning: …`.
    pub fn load(&self) -> anyhow::Result<Scene> {
        self.load_keeping(|_| true)
    }

    /// [`SceneArgs::load`] for commands that only read the geometry (form
    /// factors): a scene without emitters is no concern of theirs, so that
    /// warning is not printed.
    pub fn load_geometry(&self) -> anyhow::Result<Scene> {
        self.load_keeping(|w| !matches!(w.kind, SceneWarningKind::NoEmitter))
    }

    /// Loads the scene and prints the warnings that `keep` accepts.
    fn load_keeping(&self, keep: impl Fn(&SceneWarning) -> bool) -> anyhow::Result<Scene> {
        let spec = self.spec()?;
        let opts = scene::LoadOptions {
            split_near_faces: !self.keep_patches,
        };
        let loaded = match &spec {
            // The error names the file already.
            SceneSpec::Obj { .. } => scene::load_with(&spec, &opts)?,
            _ => scene::load_with(&spec, &opts)
                .with_context(|| format!("cannot build the {spec} preset"))?,
        };
        for w in loaded.warnings.iter().filter(|w| keep(w)) {
            eprintln!("warning: {w}");
        }
        Ok(loaded.scene)
    }
}
