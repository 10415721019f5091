//! Scene options shared by `drape`, `compare`, `view` and `bake`: they fill one `SimParams`,
//! load the avatar under the size rule, and estimate the garment's size before building it.

use super::output::Outputs;
use std::path::{Path, PathBuf};
use tryon::mesh::import::{LoadedMesh, Units};
use tryon::params::{CollisionMode, Integrator, SimParams};
use tryon::scene::{GarmentSpec, Scene};

/// Above this many particles the garment takes long to build and drape: a warning says so.
pub const WARN_PARTICLES: usize = 100_000;
/// The default most particles a garment may have; `--max-particles` raises it.
pub const DEFAULT_MAX_PARTICLES: usize = 500_000;

/// Avatar, garment and the collision parameters users tune most.
#[derive(Debug, Clone, clap::Args)]
pub struct SceneArgs {
    /// Avatar mesh (.glb, .gltf or .obj); default: the bundled mannequin.
    #[arg(long)]
    pub avatar: Option<PathBuf>,
    /// Units of the avatar file: m, dm, cm or mm (default m). Stating it also accepts a body
    /// whose height is outside 0.3..3 m.
    #[arg(long)]
    pub units: Option<String>,
    /// Drape an avatar whose height is outside 0.3..3 m (a doll, a statue, a wrong unit).
    #[arg(long)]
    pub allow_any_size: bool,
    /// Refuse garments estimated to need more particles than this (default 500000).
    #[arg(long)]
    pub max_particles: Option<usize>,
    /// Garment: a GarmentCode pattern .json, or sheet[:N]; default: the bundled t-shirt.
    #[arg(long)]
    pub garment: Option<String>,
    /// Collision method: continuous (the paper) or discrete (Vassilev).
    #[arg(long)]
    pub collision: Option<CollisionMode>,
    /// Depth/normal map side in pixels (16..8192).
    #[arg(long)]
    pub map_size: Option<u32>,
    /// Body offset ε in metres.
    #[arg(long, allow_negative_numbers = true)]
    pub epsilon: Option<f32>,
    /// Friction coefficient C_fric, 0..1.
    #[arg(long, allow_negative_numbers = true)]
    pub friction: Option<f32>,
    /// Restitution coefficient C_res, 0..1.
    #[arg(long, allow_negative_numbers = true)]
    pub restitution: Option<f32>,
    /// Garment particle spacing in metres.
    #[arg(long, allow_negative_numbers = true)]
    pub spacing: Option<f32>,
    /// Time integrator: pd (Projective Dynamics, large implicit steps), explicit (symplectic
    /// Euler at the stability bound, the paper's) or xpbd (XPBD with small steps).
    #[arg(long)]
    pub integrator: Option<Integrator>,
    /// XPBD substeps per frame (1..1000, default 20), one constraint iteration each.
    #[arg(long)]
    pub xpbd_substeps: Option<u32>,
    /// All parameters as a JSON file (the `params.all` object of a report); flags override it.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Any numeric parameter by its key, `KEY=VALUE` (repeatable; keys and ranges as in
    /// docs/params.md), applied after `--params` and the flags above.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

/// Applies one `--set KEY=VALUE` through the parameter table: an unknown key or a value that is
/// not a number in the key's range is an error naming both.
fn apply_set(p: &mut SimParams, kv: &str) -> anyhow::Result<()> {
    let Some((key, value)) = kv.split_once('=') else {
        anyhow::bail!("--set {kv}: expected KEY=VALUE, for example --set friction=0.3");
    };
    let (key, value) = (key.trim(), value.trim());
    let Some(spec) = tryon::params::spec(key) else {
        let keys: Vec<&str> = tryon::params::SPECS.iter().map(|s| s.key).collect();
        anyhow::bail!(
            "--set {kv}: unknown parameter {key:?}; numeric parameters are: {}",
            keys.join(", ")
        );
    };
    let v: f64 = value
        .parse()
        .map_err(|_| anyhow::anyhow!("--set {kv}: {value:?} is not a number"))?;
    if !spec.accepts(v) {
        anyhow::bail!(
            "--set {kv}: {key} must be {}in {} to {} {}",
            if spec.integer { "a whole number " } else { "" },
            spec.range.0,
            spec.range.1,
            spec.unit
        );
    }
    (spec.set)(p, v);
    Ok(())
}

impl SceneArgs {
    /// The parameters: defaults, then `--params`, then the flags; validated.
    pub fn sim_params(&self) -> anyhow::Result<SimParams> {
        self.sim_params_over(SimParams::default())
    }

    /// The parameters: `base` (a scene file's), then `--params`, then the flags; validated.
    pub fn sim_params_over(&self, base: SimParams) -> anyhow::Result<SimParams> {
        let mut p = match &self.params {
            Some(path) => read_params_file(path)?,
            None => base,
        };
        if let Some(c) = self.collision {
            p.collision = c;
        }
        if let Some(v) = self.map_size {
            p.map_size = v;
        }
        if let Some(v) = self.epsilon {
            p.epsilon_m = v;
        }
        if let Some(v) = self.friction {
            p.friction = v;
        }
        if let Some(v) = self.restitution {
            p.restitution = v;
        }
        if let Some(v) = self.spacing {
            p.particle_spacing_m = v;
        }
        if let Some(v) = self.integrator {
            p.integrator = v;
        }
        if let Some(v) = self.xpbd_substeps {
            p.xpbd_substeps = v;
        }
        for kv in &self.set {
            apply_set(&mut p, kv)?;
        }
        p.validate()?;
        Ok(p)
    }

    /// The garment to drape.
    pub fn garment_spec(&self) -> anyhow::Result<GarmentSpec> {
        match &self.garment {
            Some(s) => s.parse().map_err(|e: String| anyhow::anyhow!(e)),
            None => Ok(GarmentSpec::Pattern(tryon::scene::default_garment_path())),
        }
    }

    /// The avatar file.
    pub fn avatar_path(&self) -> PathBuf {
        self.avatar
            .clone()
            .unwrap_or_else(tryon::scene::default_avatar_path)
    }

    /// The unit of the avatar file (`--units`, default metres).
    pub fn units(&self) -> anyhow::Result<Units> {
        match &self.units {
            Some(u) => u.parse().map_err(|e| anyhow::anyhow!("--units: {e}")),
            None => Ok(Units::M),
        }
    }

    /// The files this scene reads, as the inputs no output may overwrite.
    pub fn outputs(&self) -> Outputs {
        let mut o = Outputs::default();
        o.input("avatar", &self.avatar_path());
        if let Ok(GarmentSpec::Pattern(p)) = self.garment_spec() {
            o.input("garment pattern", &p);
        }
        if let Some(p) = &self.params {
            o.input("parameters file", p);
        }
        o
    }

    /// Loads the avatar; a height outside 0.3..3 m is an error unless `--units` or
    /// `--allow-any-size` was given.
    pub fn load_avatar(&self) -> anyhow::Result<LoadedMesh> {
        let path = self.avatar_path();
        let loaded = tryon::scene::load_avatar(&path, self.units()?)?;
        if let Some(why) = &loaded.implausible_height {
            if self.units.is_none() && !self.allow_any_size {
                anyhow::bail!(
                    "{}: {why}; pass --units to state the file's unit, or --allow-any-size to drape it at this size",
                    path.display()
                );
            }
        }
        Ok(loaded)
    }

    /// Estimates the garment's particles at `params`' spacing before anything is built: an
    /// error above the `--max-particles` limit, a warning above [`WARN_PARTICLES`].
    pub fn check_garment_size(&self, params: &SimParams) -> anyhow::Result<usize> {
        let spec = self.garment_spec()?;
        let (particles, what) = match &spec {
            GarmentSpec::Sheet { particles } => (*particles, format!("sheet:{particles}")),
            GarmentSpec::Pattern(p) => {
                let pattern = tryon::garment::read_pattern(p)?;
                let n = tryon::garment::pattern::estimate_particles(
                    &pattern,
                    params.particle_spacing_m as f64,
                );
                (n.min(usize::MAX as f64) as usize, p.display().to_string())
            }
        };
        check_particles(&what, particles, params, self.max_particles)?;
        Ok(particles)
    }

    /// Loads the avatar and builds the garment on it ([`SceneArgs::load_avatar`],
    /// [`SceneArgs::check_garment_size`] first).
    pub fn load_scene(&self, params: &SimParams) -> anyhow::Result<Scene> {
        let loaded = self.load_avatar()?;
        let particles = self.check_garment_size(params)?;
        let spinner = super::progress::garment_spinner(particles);
        let scene = Scene::from_loaded(loaded, &self.avatar_path(), &self.garment_spec()?, params);
        spinner.finish_and_clear();
        scene
    }
}

/// The work rule for a garment of `particles`: refused above `max` (default
/// [`DEFAULT_MAX_PARTICLES`]) naming `--max-particles`, warned above [`WARN_PARTICLES`].
pub fn check_particles(
    what: &str,
    particles: usize,
    params: &SimParams,
    max: Option<usize>,
) -> anyhow::Result<()> {
    let limit = max.unwrap_or(DEFAULT_MAX_PARTICLES);
    if particles > limit {
        anyhow::bail!(
            "{what}: the garment would need about {particles} particles at {} m spacing, more than the limit of {limit}; pass --max-particles {particles} to build it anyway (minutes of work), or a larger --spacing",
            params.particle_spacing_m
        );
    }
    if particles > WARN_PARTICLES {
        eprintln!(
            "tryon: warning: {what}: about {particles} particles at {} m spacing; building and draping it will take a while",
            params.particle_spacing_m
        );
    }
    Ok(())
}

/// Reads a `--params` file: a parameter object (the `params.all` of a report), or a whole
/// drape report, whose `params.all` is taken. Unknown keys are an error naming the nearest
/// known one.
pub fn read_params_file(path: &Path) -> anyhow::Result<SimParams> {
    let text = tryon::mesh::read::read_input_text(path, tryon::mesh::read::PARAMS)?;
    let shown = path.display();
    let mut v: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("parameters file {shown}: malformed JSON: {e}"))?;
    if let Some(all) = v.pointer("/params/all") {
        eprintln!("tryon: {shown} is a drape report: using its params.all");
        v = all.clone();
    }
    let serde_json::Value::Object(map) = &v else {
        anyhow::bail!(
            "parameters file {shown}: expected a JSON object of parameters (the params.all of a report)"
        );
    };
    let known = known_param_keys();
    for key in map.keys() {
        if !known.iter().any(|k| k == key) {
            let near = nearest(key, &known);
            anyhow::bail!(
                "parameters file {shown}: unknown parameter {key:?}{}",
                match near {
                    Some(n) => format!("; did you mean {n:?}?"),
                    None => format!("; known parameters: {}", known.join(", ")),
                }
            );
        }
    }
    serde_json::from_value(v).map_err(|e| anyhow::anyhow!("parameters file {shown}: {e}"))
}

/// The parameter names, as serde writes them.
fn known_param_keys() -> Vec<String> {
    match serde_json::to_value(SimParams::default()) {
        Ok(serde_json::Value::Object(m)) => m.keys().cloned().collect(),
        _ => Vec::new(),
    }
}

/// The known key nearest `key` (edit distance at most a third of its length, at least 2).
fn nearest<'a>(key: &str, known: &'a [String]) -> Option<&'a str> {
    let best = known
        .iter()
        .map(|k| (edit_distance(key, k), k.as_str()))
        .min()?;
    (best.0 <= (key.chars().count() / 3).max(2)).then_some(best.1)
}

/// Levenshtein distance between `a` and `b`, in characters.
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let cur = row[j + 1];
            row[j + 1] = (prev + usize::from(ca != *cb)).min(row[j] + 1).min(cur + 1);
            prev = cur;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typos_name_the_nearest_parameter() {
        let known = known_param_keys();
        assert!(known.iter().any(|k| k == "map_size"), "{known:?}");
        assert_eq!(nearest("map_sise", &known), Some("map_size"));
        assert_eq!(nearest("epsilonm", &known), Some("epsilon_m"));
        assert_eq!(nearest("zzzzzzzzzzzzzzzz", &known), None);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
    }
}
