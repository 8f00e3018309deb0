//! The options of `pathlight render`.

use std::ops::Range;
use std::path::PathBuf;
use std::str::FromStr;

use clap::Args;

use super::args::{file_size, image_side, positive};
use super::plan::{ShardSpec, parse_pass_range, parse_shard};
use crate::accel::BackendKind;
use crate::accel::embree::Isa;
use crate::film::LayerSet;
use crate::integrator::{PathLoop, Roulette, Strategy};
use crate::material::Microfacet;
use crate::sampler::SamplerKind;
use crate::scene;

/// Options of `pathlight render`.
#[derive(Args, Debug, Clone)]
pub struct RenderArgs {
    /// The `.scn` file; the bundled test scene when omitted (with --resume: the state's).
    pub scene: Option<PathBuf>,
    /// Output image(s), format by extension: .exr (linear), .png (sRGB), .hdr. Repeatable.
    #[arg(short, long = "output", value_name = "OUT")]
    pub outputs: Vec<PathBuf>,
    /// Passes (samples per pixel) of the whole render. Default 256 when --time is not
    /// given either.
    #[arg(long, value_name = "N", value_parser = positive)]
    pub spp: Option<u32>,
    /// Stop after the pass that crosses this many seconds.
    #[arg(long, value_name = "SECONDS")]
    pub time: Option<f64>,
    /// Stop once the image's estimated mean relative standard error is at most E (e.g.
    /// 0.01 for 1 %), checked every 4 passes; with --spp or --time, whichever comes first
    /// (alone, it renders until the target is reached or Ctrl-C). Implies
    /// --error-estimate.
    #[arg(long, value_name = "E", conflicts_with_all = ["passes", "shard"])]
    pub target_error: Option<f64>,
    /// Adaptive sampling aiming at an image relative error T (0.02: 2 %): after a
    /// minimum number of passes, and then every 16, pixels stop once they hold their share
    /// of the allocation that reaches T at the least cost (passes in proportion to each
    /// pixel's per-pass error, pooled over its 7×7 neighbourhood); the render ends when
    /// none is left, or at --spp / --time. Implies --error-estimate. See docs/adaptive.md.
    #[arg(long, value_name = "T")]
    pub adaptive: Option<f64>,
    /// With --adaptive: the passes every pixel gets before the first stop (rounded up to
    /// a multiple of 16). Default: Cycles' rule, max(4, ⌈16/T^0.3⌉), so rounded.
    #[arg(long, value_name = "N", value_parser = positive, requires = "adaptive")]
    pub adaptive_min: Option<u32>,
    /// Estimate the image's error: deal the passes to 4 interleaved error groups, each its
    /// own Sobol scramble, so that the summary and --stats give the relative error (and
    /// the variance layer can be written). Costs the Sobol sampler some stratification
    /// (bundled scene: 11 % more variance at 64 passes, 6 % at 256, 2 % at 1024) and 144
    /// more bytes of film per pixel. Implied by --target-error and --aov variance; a
    /// resumed render keeps the groups its state has. Default: one group, no estimate.
    #[arg(long)]
    pub error_estimate: bool,
    /// Output layers beside the image: any of albedo, normal, depth (the first visible
    /// surface, as denoisers take them) and variance (of each pixel's mean), comma-separated.
    /// EXR outputs hold them as channels; PNG and HDR outputs get NAME.LAYER.EXT files.
    #[arg(long = "aov", value_name = "LIST", value_parser = parse_from_str::<LayerSet>)]
    pub layers: Option<LayerSet>,
    /// After the last pass, also write each output denoised by Intel Open Image Denoise
    /// (guided by the albedo and normal of the first visible surface) as
    /// NAME.denoised.EXT (checkpoints are not denoised); the noisy image stays the
    /// unbiased result. Needs a build with the `denoise` feature.
    #[arg(long, conflicts_with_all = ["passes", "shard"])]
    pub denoise: bool,
    /// Also write the image (and the state) after these pass counts, as NAME-N.EXT beside
    /// each output.
    #[arg(long, value_name = "LIST", value_delimiter = ',', value_parser = positive)]
    pub checkpoints: Vec<u32>,
    /// How paths find light: mis (multiple importance sampling, the default), explicit
    /// (the chapter's next-event estimation, 0.5/0.5) or implicit (BRDF sampling only).
    #[arg(long, value_parser = parse_from_str::<Strategy>)]
    pub integrator: Option<Strategy>,
    /// The sample generator: sobol (Owen-scrambled Sobol points, the default) or
    /// independent.
    #[arg(long, value_parser = parse_from_str::<SamplerKind>)]
    pub sampler: Option<SamplerKind>,
    /// Russian roulette: throughput (on the path weight, at most 0.95) or chapter (0.8 at
    /// every bounce). Default: throughput for mis, chapter for implicit and explicit.
    #[arg(long = "rr", value_name = "ROULETTE", value_parser = parse_from_str::<Roulette>)]
    pub roulette: Option<Roulette>,
    /// Throughput roulette: bounces that always continue before it starts (the first
    /// visible surface is bounce 0). Default 2.
    #[arg(long, value_name = "N")]
    pub rr_depth: Option<u32>,
    /// Scatter at most N times per path (pbrt's maxdepth): 0 shows only the lights seen
    /// directly, 1 direct lighting. The light of longer paths is dropped, so the image is
    /// darker than the converged one. Default: no limit (Russian roulette ends paths).
    #[arg(long, value_name = "N")]
    pub max_depth: Option<u32>,
    /// The normal distribution of glossy materials (brdf lines with ks > 0): ggx (the
    /// default), beckmann or phong.
    #[arg(long, value_parser = parse_from_str::<Microfacet>)]
    pub microfacet: Option<Microfacet>,
    /// The path loop: wavefront (the paths of a row advance stage by stage, ray queries
    /// in batches; the default) or scalar (one path at a time, the chapter's loop as
    /// written). Both give the same image bit for bit.
    #[arg(long = "loop", value_name = "LOOP", value_parser = parse_from_str::<PathLoop>)]
    pub path_loop: Option<PathLoop>,
    /// The ray-query backend: embree (the default), obvhs (or brute, the slow test
    /// reference).
    #[arg(long, value_parser = parse_from_str::<BackendKind>)]
    pub backend: Option<BackendKind>,
    /// Pin Embree's instruction set (sse2, sse4.2, avx, avx2, avx512), so machines with
    /// different CPUs render the same bits; default: Embree's choice ("unpinned").
    #[arg(long, value_parser = parse_from_str::<Isa>)]
    pub isa: Option<Isa>,
    /// Seed of the random streams (the same seed gives the same image). Default 0.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long, value_parser = positive)]
    pub threads: Option<u32>,
    /// Override the scene's image width (keeps the camera's vertical field of view).
    #[arg(long, value_parser = image_side)]
    pub width: Option<u32>,
    /// Override the scene's image height.
    #[arg(long, value_parser = image_side)]
    pub height: Option<u32>,
    /// Refuse scene and mesh files larger than this (bytes, or with K, M, G, T).
    #[arg(long, value_name = "SIZE", default_value = "4G", value_parser = file_size)]
    pub max_file_size: u64,
    /// Keep the render's exact state in FILE, for `pathlight merge` and `--resume`:
    /// written at every checkpoint, every --state-every seconds and at exit.
    #[arg(long, value_name = "FILE")]
    pub state: Option<PathBuf>,
    /// Also write the state every SECONDS while rendering.
    #[arg(long, value_name = "SECONDS")]
    pub state_every: Option<f64>,
    /// Render only passes A..B (half-open) of the --spp passes (default B); needs --state.
    #[arg(long, value_name = "A..B", value_parser = parse_pass_range, requires = "state", conflicts_with_all = ["shard", "resume"])]
    pub passes: Option<Range<u32>>,
    /// Render shard I of K (I from 0) of the --spp passes; `auto` takes I and K from a
    /// Slurm job array or a Kubernetes Indexed Job. Needs --state. Under --adaptive, of
    /// the round's passes: the first round's, or with --resume the next round's.
    #[arg(long, value_name = "I/K|auto", value_parser = parse_shard, requires = "state")]
    pub shard: Option<ShardSpec>,
    /// With --shard auto in a Kubernetes Indexed Job: the number of shards.
    #[arg(long, value_name = "K", value_parser = positive, requires = "shard")]
    pub shard_count: Option<u32>,
    /// Continue the render saved in STATE (its scene and settings); writes STATE again
    /// unless --state names another file. With --spp, a whole render goes on to N passes.
    #[arg(long, value_name = "STATE")]
    pub resume: Option<PathBuf>,
    /// Also write what the render did as JSON (scene, settings, per-pass times, rays,
    /// dropped samples, peak memory, files; the fields: docs/outputs.md).
    #[arg(long, value_name = "FILE.json")]
    pub stats: Option<PathBuf>,
    /// Make the scene's warnings (an albedo above 1, transmission) errors (nothing is
    /// rendered), and dropped (NaN, infinite) samples too (the image is still written, the
    /// exit status is non-zero).
    #[arg(long)]
    pub strict: bool,
    /// No progress bar and no summary (warnings are still printed).
    #[arg(short, long)]
    pub quiet: bool,
    /// Also print the scene loader's minor remarks.
    #[arg(short, long)]
    pub verbose: bool,
}

impl Default for RenderArgs {
    fn default() -> Self {
        RenderArgs {
            scene: None,
            outputs: Vec::new(),
            spp: None,
            time: None,
            target_error: None,
            adaptive: None,
            adaptive_min: None,
            error_estimate: false,
            layers: None,
            denoise: false,
            checkpoints: Vec::new(),
            integrator: None,
            sampler: None,
            roulette: None,
            rr_depth: None,
            max_depth: None,
            microfacet: None,
            path_loop: None,
            backend: None,
            isa: None,
            seed: None,
            threads: None,
            width: None,
            height: None,
            max_file_size: scene::MAX_FILE_SIZE,
            state: None,
            state_every: None,
            passes: None,
            shard: None,
            shard_count: None,
            resume: None,
            stats: None,
            strict: false,
            quiet: false,
            verbose: false,
        }
    }
}

fn parse_from_str<T: FromStr<Err = String>>(s: &str) -> Result<T, String> {
    s.parse()
}
