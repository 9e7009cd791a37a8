//! `dancegraph generate MUSIC -o OUT`: a whole dance for a song.

use std::path::PathBuf;

use anyhow::Context;

use super::common::{runtime, spinner, DatabaseArgs};
use crate::generate::{GenerateOptions, OutputFormat, Strategy};
use crate::store;

/// Largest music file read (the analysis caps duration and size again).
const MAX_MUSIC_BYTES: u64 = 256 * 1024 * 1024;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// Music file (WAV, FLAC, MP3, Ogg Vorbis, Opus in Ogg or WebM, AAC/ALAC in MP4).
    pub music: PathBuf,
    /// Where to write the dance.
    #[arg(short, long)]
    pub output: PathBuf,
    #[command(flatten)]
    pub db: DatabaseArgs,
    /// Output format; by default from the output's extension (.glb, .json, .bvh.json,
    /// else bvh).
    #[arg(long, value_enum)]
    pub format: Option<OutputFormat>,
    /// Put the dance on this character: a BVH (hierarchy and one frame) or a glTF skin.
    #[arg(long)]
    pub rig: Option<PathBuf>,
    /// The rig's joint naming convention (cmu, mixamo, smpl, unreal, daz); detected by default.
    #[arg(long, requires = "rig")]
    pub rig_preset: Option<String>,
    /// JSON file mapping body roles to the rig's joint names, over the preset.
    #[arg(long, requires = "rig")]
    pub rig_mapping: Option<PathBuf>,
    /// Metres per rig unit, when the file's unit is not recognised.
    #[arg(long, requires = "rig")]
    pub rig_unit_m: Option<f64>,
    #[arg(long, value_enum, default_value = "matched")]
    pub strategy: Strategy,
    /// Seed for every random choice: same input and seed, same output.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Output frame rate.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Dance only in this style of the library (the bundled one has modern, salsa,
    /// lambada and charleston), or `any`.
    #[arg(long, default_value = "any")]
    pub style: String,
    /// Also write the match report (JSON) here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Synthesis post-passes to run: `all` (default), `no-foot-lock`, or `none` (no
    /// transition blends either), to measure what each pass does to the dance.
    #[arg(long, value_enum, default_value = "all")]
    pub passes: Passes,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Passes {
    All,
    NoFootLock,
    None,
}

impl Passes {
    fn options(self) -> crate::synthesis::SynthesisOptions {
        let mut o = crate::synthesis::SynthesisOptions::default();
        if self != Passes::All {
            o.foot_lock = None;
        }
        if self == Passes::None {
            o.blend_s = 0.0;
        }
        o
    }
}

/// Largest rig file read.
const MAX_RIG_BYTES: u64 = 64 * 1024 * 1024;

fn load_rig(args: &Args) -> anyhow::Result<Option<crate::rig::Rig>> {
    let Some(path) = &args.rig else {
        return Ok(None);
    };
    let preset = match args.rig_preset.as_deref() {
        None | Some("auto") => None,
        Some(p) => Some(
            crate::rig::Preset::parse(p).with_context(|| format!("unknown rig preset `{p}`"))?,
        ),
    };
    let mapping = match &args.rig_mapping {
        None => Default::default(),
        Some(m) => {
            let text = crate::store::sources::read_capped(m, MAX_RIG_BYTES)?;
            serde_json::from_slice(&text)
                .with_context(|| format!("{}: a JSON object of role → joint name", m.display()))?
        }
    };
    let opts = crate::rig::RigOptions {
        preset,
        mapping,
        unit_m: args.rig_unit_m,
    };
    let bytes = crate::store::sources::read_capped(path, MAX_RIG_BYTES)?;
    let name = path
        .file_stem()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "rig".into());
    let rig = crate::rig::Rig::from_bytes(&name, &bytes, &opts)
        .with_context(|| path.display().to_string())?;
    Ok(Some(rig))
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let format = args.format.unwrap_or_else(|| {
        args.output
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(OutputFormat::from_file_name)
            .unwrap_or(OutputFormat::Bvh)
    });
    let music = crate::store::sources::read_capped(&args.music, MAX_MUSIC_BYTES)?;
    let opts = GenerateOptions {
        strategy: args.strategy,
        seed: args.seed,
        fps: args.fps,
        format,
        style: crate::generate::style_option(&args.style),
        rig: load_rig(&args)?,
        ..GenerateOptions::default()
    };
    let bar = spinner("loading the motion library");
    let library = runtime()?.block_on(async {
        let pool = store::open(&args.db.database).await?;
        if store::ensure_bundled_library(&pool, &args.db.library).await? {
            tracing::info!("ingested the bundled motion library");
        }
        let library = store::load_library(&pool, &args.db.library).await?;
        pool.close().await;
        anyhow::Ok(library)
    })?;
    let passes = args.passes.options();
    let generated = crate::generate::generate_with(
        &library,
        &music,
        &opts,
        &passes,
        &[format],
        &mut |stage, _| {
            bar.set_message(stage.to_string());
            true
        },
    )
    .with_context(|| format!("{}", args.music.display()))?;
    bar.finish_and_clear();
    for w in &generated.warnings {
        eprintln!("warning: {w}");
    }
    let body = generated
        .output(format)
        .with_context(|| format!("the pipeline made no {} output", format.name()))?;
    std::fs::write(&args.output, body)
        .with_context(|| format!("cannot write {}", args.output.display()))?;
    if let Some(path) = &args.report {
        std::fs::write(path, &generated.report)
            .with_context(|| format!("cannot write {}", path.display()))?;
    }
    Ok(())
}
