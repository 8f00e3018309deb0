//! The markdown tables `pathlight bench` prints, with the targets beside the numbers.

mod targets;

use super::{BACKENDS, BenchArgs, ScaleResult, SceneResult};
use crate::accel::BackendKind;
use crate::integrator::Stage;
use std::fmt::Write;
use std::time::Duration;

/// Render ray rate (1 thread) ÷ raw Embree rate on the same rays: at least this.
pub const TARGET_RENDER_VS_RAW: f64 = 0.75;
/// obvhs render time ÷ Embree render time: at most this.
pub const TARGET_OBVHS_VS_EMBREE: f64 = 2.0;
/// Render speed-up from 1 thread to 2 cores: at least this.
pub const TARGET_SCALING_2: f64 = 1.85;
/// Per-ray cost at 1M+ triangles ÷ at 5k: at most this.
pub const TARGET_COST_GROWTH: f64 = 2.5;
/// Peak bytes per triangle at 1M+ triangles: at most this.
pub const TARGET_BYTES_PER_TRI: f64 = 150.0;
/// Steps of at least this many triangles are judged by the large-scene targets.
const LARGE: usize = 1_000_000;

/// Everything one run measured.
pub struct Report<'a> {
    pub args: &'a BenchArgs,
    pub threads: usize,
    pub scenes: &'a [SceneResult],
    pub scale: &'a [ScaleResult],
    pub elapsed: Duration,
    /// `/proc/loadavg` when the run started.
    pub load_start: Option<String>,
}

/// A markdown table.
fn table(header: &[&str], rows: &[Vec<String>]) -> String {
    let mut s = format!("| {} |\n|", header.join(" | "));
    for _ in header {
        s.push_str("---|");
    }
    s.push('\n');
    for r in rows {
        let _ = writeln!(s, "| {} |", r.join(" | "));
    }
    s
}

/// (render time − replay time of the same rays) ÷ rays, in ns (on-CPU time where known).
fn non_query_ns(render: &super::measure::RenderTiming, raw: &super::measure::Replay) -> f64 {
    let rays = render.rays.total().max(1) as f64;
    render.time.best().as_secs_f64() * 1e9 / rays - raw.mix_ns()
}

fn verdict(ok: bool) -> String {
    if ok {
        "met".into()
    } else {
        "**missed**".into()
    }
}

fn idx(kind: BackendKind) -> usize {
    BACKENDS.iter().position(|&k| k == kind).unwrap_or(0)
}

const E: usize = 0;
const O: usize = 1;

/// The first three fields of `/proc/loadavg`.
pub fn load_average() -> Option<String> {
    let s = std::fs::read_to_string("/proc/loadavg").ok()?;
    Some(s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
}

fn cpu_model() -> Option<String> {
    let s = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    let line = s.lines().find(|l| l.starts_with("model name"))?;
    Some(line.split_once(':')?.1.trim().to_string())
}

fn embree_version() -> &'static str {
    if cfg!(embree4) {
        "Embree 4"
    } else {
        "Embree 3"
    }
}

fn mb(x: f64) -> String {
    format!("{x:.2}")
}

impl Report<'_> {
    /// All tables, the targets last.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let a = self.args;
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let _ = writeln!(s, "## pathlight bench\n");
        let cmd: Vec<String> = std::env::args().skip(1).collect();
        let _ = writeln!(s, "`pathlight {}`  ", cmd.join(" "));
        let _ = writeln!(
            s,
            "{} · {cores} cores · load average {} at start, {} at end · {} · integrator {} · \
             {} passes per render · fastest of {} · whole run {:.0} s\n",
            cpu_model().unwrap_or_else(|| "unknown CPU".into()),
            self.load_start.as_deref().unwrap_or("n/a"),
            load_average().as_deref().unwrap_or("n/a"),
            embree_version(),
            a.integrator,
            a.passes,
            a.reps,
            self.elapsed.as_secs_f64()
        );
        if super::measure::thread_cpu().is_none() {
            s += "**No per-thread CPU clock here: \"on-CPU\" numbers below are wall time.**\n\n";
        }
        s += &self.throughput_table();
        s += &self.render_table();
        s += &self.wavefront_table();
        s += &self.stage_table();
        s += &self.scaling_table();
        s += &self.scale_table();
        s += &self.targets_table();
        s
    }

    fn throughput_table(&self) -> String {
        let rows: Vec<Vec<String>> = self
            .scenes
            .iter()
            .map(|r| {
                let (e, o) = (&r.replay[E], &r.replay[O]);
                vec![
                    r.name.clone(),
                    r.triangles.to_string(),
                    format!("{}×{}", r.size.0, r.size.1),
                    format!("{} + {}", r.recorded.0, r.recorded.1),
                    mb(e.closest_mrays()),
                    mb(o.closest_mrays()),
                    format!("{:.2}", o.closest_mrays() / e.closest_mrays()),
                    mb(e.occlusion_mrays()),
                    mb(o.occlusion_mrays()),
                    format!("{:.2}", o.occlusion_mrays() / e.occlusion_mrays()),
                    format!(
                        "{:.3} / {:.3}",
                        r.build[E].as_secs_f64(),
                        r.build[O].as_secs_f64()
                    ),
                ]
            })
            .collect();
        format!(
            "### Ray throughput on the recorded mix (1 thread, Mray/s by on-CPU time)\n\n{}\n",
            table(
                &[
                    "scene",
                    "triangles",
                    "image",
                    "rays (closest + occlusion)",
                    "Embree closest",
                    "obvhs closest",
                    "obvhs/Embree",
                    "Embree occlusion",
                    "obvhs occlusion",
                    "obvhs/Embree",
                    "build s (Embree / obvhs)",
                ],
                &rows
            )
        )
    }

    fn render_table(&self) -> String {
        let mut rows = Vec::new();
        for r in self.scenes {
            for kind in BACKENDS {
                let k = idx(kind);
                let (render, raw) = (&r.render_1[k], &r.replay[k]);
                let raw_embree = r.replay[E].mix_mrays();
                let ms =
                    |d: Duration| format!("{:.1}", d.as_secs_f64() * 1e3 / render.passes as f64);
                rows.push(vec![
                    r.name.clone(),
                    kind.to_string(),
                    ms(render.time.wall),
                    render.time.cpu.map_or_else(|| "n/a".into(), ms),
                    mb(render.mrays()),
                    mb(raw.mix_mrays()),
                    format!("{:.2}", render.mrays() / raw.mix_mrays()),
                    format!("{:.0}", non_query_ns(render, raw)),
                    format!("{:.2}", render.mrays() / raw_embree),
                    format!("{:.2}", render.mrays_wall() / r.replay[E].mix_mrays_wall()),
                    format!(
                        "{:.2}",
                        render.time.best().as_secs_f64() / r.render_1[E].time.best().as_secs_f64()
                    ),
                ]);
            }
        }
        format!(
            "### Render ray rate vs raw ray rate on the same rays (1 thread)\n\n\
             Rates by on-CPU time; the wall-time ratio is given beside. Non-query ns/ray = \
             (render time − replay time of the same rays) ÷ rays: what the integrator, the \
             sampler and the film cost per ray, beside the queries.\n\n{}\n",
            table(
                &[
                    "scene",
                    "backend",
                    "ms per pass (wall)",
                    "ms per pass (on CPU)",
                    "render Mray/s",
                    "raw Mray/s (this backend)",
                    "render ÷ raw (this backend)",
                    "non-query ns/ray",
                    "render ÷ raw Embree",
                    "same, by wall time",
                    "render time ÷ Embree's",
                ],
                &rows
            )
        )
    }

    fn wavefront_table(&self) -> String {
        let mut rows = Vec::new();
        let pct =
            |o: Option<f64>| o.map_or_else(|| "n/a".into(), |o| format!("{:.0} %", 100.0 * o));
        for r in self.scenes {
            for kind in BACKENDS {
                let k = idx(kind);
                let (wave, scalar, raw) = (&r.render_1[k], &r.render_1_scalar[k], &r.replay[k]);
                rows.push(vec![
                    r.name.clone(),
                    kind.to_string(),
                    mb(scalar.mrays()),
                    mb(wave.mrays()),
                    format!(
                        "{:.2}",
                        wave.time.best().as_secs_f64() / scalar.time.best().as_secs_f64()
                    ),
                    mb(raw.mix_mrays()),
                    mb(raw.batched_mrays()),
                    format!("{:.2}", scalar.mrays() / raw.mix_mrays()),
                    format!("{:.2}", wave.mrays() / raw.batched_mrays()),
                    pct(r.closest_occupancy),
                    pct(r.occlusion_occupancy),
                ]);
            }
        }
        format!(
            "### The wavefront loop against the scalar loop (1 thread)\n\n\
             Each loop's render against the raw rate of its own queries: the scalar loop's \
             one at a time, the wavefront's replayed in the batches it asked them in \
             (camera packets, batches of extension and shadow rays). Occupancy: the share \
             of 8-wide packet lanes the wavefront's batches fill.\n\n{}\n",
            table(
                &[
                    "scene",
                    "backend",
                    "scalar Mray/s",
                    "wavefront Mray/s",
                    "wavefront time ÷ scalar",
                    "raw Mray/s, single rays",
                    "raw Mray/s, batches",
                    "scalar ÷ raw single",
                    "wavefront ÷ raw batches",
                    "closest lanes filled",
                    "shadow lanes filled",
                ],
                &rows
            )
        )
    }

    fn stage_table(&self) -> String {
        let mut rows = Vec::new();
        for r in self.scenes {
            for kind in BACKENDS {
                let st = &r.stages[idx(kind)];
                let total = st.total_ns().max(1) as f64;
                let mut row = vec![r.name.clone(), kind.to_string()];
                for stage in Stage::ALL {
                    row.push(format!(
                        "{:.0} ({:.0} %)",
                        st.ns_per_path(stage),
                        100.0 * st.ns[stage as usize] as f64 / total
                    ));
                }
                rows.push(row);
            }
        }
        let mut head = vec!["scene", "backend"];
        head.extend(Stage::ALL.map(Stage::name));
        format!(
            "### Wavefront stages (1 thread)\n\n\
             Nanoseconds per path (or ray) each stage ran over, and its share of the \
             row's time. Shade is the stage in 8-wide lanes; the query stages are the \
             backend's.\n\n{}\n",
            table(&head, &rows)
        )
    }

    fn scaling_table(&self) -> String {
        let mut rows = Vec::new();
        for r in self.scenes {
            for kind in BACKENDS {
                let k = idx(kind);
                let (one, n) = (&r.render_1[k], &r.render_n[k]);
                let sp = n.passes_per_sec() / one.passes_per_sec();
                rows.push(vec![
                    r.name.clone(),
                    kind.to_string(),
                    format!("{:.2}", one.passes_per_sec()),
                    format!("{:.2}", n.passes_per_sec()),
                    format!("{sp:.2}×"),
                    format!("{:.2}×", r.control_scaling),
                    format!("{:.0} %", 100.0 * sp / r.control_scaling),
                    match (n.work, one.work) {
                        (Some(a), Some(b)) => {
                            format!("{:.2}", a.as_secs_f64() / b.as_secs_f64().max(1e-12))
                        }
                        _ => "n/a".into(),
                    },
                ]);
            }
        }
        format!(
            "### Thread scaling (render passes per second, wall time)\n\n\
             `control` is the speed-up of a trivially parallel arithmetic loop on the same \
             threads, measured in turn with the renders: what the machine offers at the moment (other \
             processes on the cores lower it). `of control` = render speed-up ÷ control. \
             `work` = on-CPU time of all threads for one render on {} threads ÷ on 1 thread: \
             near 1 means the parallel render does no extra work, so on idle cores it would \
             scale by about the thread count, less its serial parts.\n\n{}\n",
            self.threads,
            table(
                &[
                    "scene",
                    "backend",
                    "1 thread",
                    &format!("{} threads", self.threads),
                    "speed-up",
                    "control",
                    "of control",
                    "work",
                ],
                &rows
            )
        )
    }

    fn scale_table(&self) -> String {
        let Some(first) = self.scale.first() else {
            return String::new();
        };
        let mut rows = Vec::new();
        for step in self.scale {
            for kind in BACKENDS {
                let k = idx(kind);
                let rp = &step.replay[k];
                let mem = match &step.memory[k] {
                    Ok(m) => {
                        let per = |b: u64| format!("{:.0}", b as f64 / m.triangles.max(1) as f64);
                        vec![
                            per(m.scene),
                            per(m.build_peak),
                            format!("{:.0}", m.total_per_triangle()),
                            per(m.retained),
                        ]
                    }
                    Err(e) => vec![format!("n/a ({e})"), "".into(), "".into(), "".into()],
                };
                let mut row = vec![
                    step.triangles.to_string(),
                    kind.to_string(),
                    format!("{:.3}", step.build[k].as_secs_f64()),
                    format!("{:.0}", rp.mix_ns()),
                    format!("{:.2}×", rp.mix_ns() / first.replay[k].mix_ns()),
                    mb(rp.closest_mrays()),
                    mb(rp.occlusion_mrays()),
                ];
                row.extend(mem);
                rows.push(row);
            }
        }
        format!(
            "### Scale series: the room with a dense mesh (each scene's own recorded mix, 1 thread, on-CPU time)\n\n\
             Memory in bytes per triangle of the scene: `scene` = resident growth from generating \
             the scene, `build peak` = peak growth while building the backend, `total` = scene + \
             build peak, `kept` = growth still resident after the build.\n\n{}\n",
            table(
                &[
                    "triangles",
                    "backend",
                    "build s",
                    "ns/ray",
                    "vs smallest",
                    "closest Mray/s",
                    "occlusion Mray/s",
                    "scene B/tri",
                    "build peak B/tri",
                    "total B/tri",
                    "kept B/tri",
                ],
                &rows
            )
        )
    }
}

#[cfg(test)]
mod tests {
    use super::super::measure::{RenderTiming, Replay, Times};
    use super::*;
    use crate::integrator::RayCounts;

    fn times(ms: u64) -> Times {
        Times {
            wall: Duration::from_millis(ms),
            cpu: Some(Duration::from_millis(ms)),
        }
    }

    #[test]
    fn non_query_cost_is_render_minus_replay_per_ray() {
        // 1e6 rays: a 300 ms render against 100 + 100 ms of replayed queries leaves
        // 100 ms of other work, 100 ns per ray.
        let render = RenderTiming {
            passes: 1,
            threads: 1,
            rays: RayCounts {
                primary: 200_000,
                bounce: 300_000,
                shadow: 500_000,
                below_surface: 0,
            },
            time: times(300),
            work: None,
        };
        let raw = Replay {
            closest_rays: 500_000,
            occlusion_rays: 500_000,
            closest: times(100),
            occlusion: times(100),
            closest_batched: times(80),
            occlusion_batched: times(20),
        };
        assert!((raw.batched_mrays() - 10.0).abs() < 1e-9);
        assert!((non_query_ns(&render, &raw) - 100.0).abs() < 1e-6);
    }
}
