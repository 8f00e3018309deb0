//! The targets table: each target of the project beside the number it is judged on.

use super::{E, O, Report, idx, table, verdict};
use super::{
    LARGE, TARGET_BYTES_PER_TRI, TARGET_COST_GROWTH, TARGET_OBVHS_VS_EMBREE, TARGET_RENDER_VS_RAW,
    TARGET_SCALING_2,
};
use crate::bench::{BACKENDS, ScaleResult};

impl Report<'_> {
    pub(super) fn targets_table(&self) -> String {
        let mut rows: Vec<Vec<String>> = Vec::new();
        for r in self.scenes {
            let ratio = r.render_1[E].mrays() / r.replay[E].mix_mrays();
            let ratio_wall = r.render_1[E].mrays_wall() / r.replay[E].mix_mrays_wall();
            rows.push(vec![
                format!(
                    "{}: render rate ≥ {TARGET_RENDER_VS_RAW} × raw Embree",
                    r.name
                ),
                format!("{ratio:.3}× on CPU ({ratio_wall:.3}× by wall time)"),
                verdict(ratio >= TARGET_RENDER_VS_RAW),
            ]);
            let t =
                r.render_1[O].time.best().as_secs_f64() / r.render_1[E].time.best().as_secs_f64();
            let t_wall =
                r.render_1[O].time.wall.as_secs_f64() / r.render_1[E].time.wall.as_secs_f64();
            rows.push(vec![
                format!(
                    "{}: obvhs render time ≤ {TARGET_OBVHS_VS_EMBREE} × Embree's",
                    r.name
                ),
                format!("{t:.3}× on CPU ({t_wall:.3}× by wall time)"),
                verdict(t <= TARGET_OBVHS_VS_EMBREE),
            ]);
            for kind in BACKENDS {
                let k = idx(kind);
                let sp = r.render_n[k].passes_per_sec() / r.render_1[k].passes_per_sec();
                let (goal, note) = if self.threads == 2 {
                    (TARGET_SCALING_2, "")
                } else {
                    // Scale the 2-core goal's efficiency to the threads used.
                    (
                        TARGET_SCALING_2 / 2.0 * self.threads as f64,
                        " (2-core goal's efficiency)",
                    )
                };
                rows.push(vec![
                    format!(
                        "{}: {kind} scaling 1 → {} threads ≥ {goal:.2}×{note}",
                        r.name, self.threads
                    ),
                    format!(
                        "{sp:.3}× (a parallel loop got {:.2}× at the time)",
                        r.control_scaling
                    ),
                    verdict(sp >= goal),
                ]);
            }
        }
        let first = self.scale.first();
        let large: Vec<&ScaleResult> = self.scale.iter().filter(|s| s.triangles >= LARGE).collect();
        if large.is_empty() {
            rows.push(vec![
                "per-ray cost and memory at 1M+ triangles".into(),
                "not measured (raise --max-triangles or drop it)".into(),
                "n/a".into(),
            ]);
        }
        for step in &large {
            for kind in BACKENDS {
                let k = idx(kind);
                if let Some(f) = first {
                    let g = step.replay[k].mix_ns() / f.replay[k].mix_ns();
                    rows.push(vec![
                        format!(
                            "{kind}: per-ray cost {} → {} triangles ≤ {TARGET_COST_GROWTH}×",
                            f.triangles, step.triangles
                        ),
                        format!("{g:.3}×"),
                        verdict(g <= TARGET_COST_GROWTH),
                    ]);
                }
                match &step.memory[k] {
                    Ok(m) => {
                        let b = m.total_per_triangle();
                        rows.push(vec![
                            format!(
                                "{kind}: peak memory at {} triangles ≤ {TARGET_BYTES_PER_TRI} B/tri",
                                step.triangles
                            ),
                            format!(
                                "{b:.0} B/tri (scene {:.0} + build {:.0})",
                                m.scene as f64 / m.triangles.max(1) as f64,
                                m.build_per_triangle()
                            ),
                            verdict(b <= TARGET_BYTES_PER_TRI),
                        ]);
                    }
                    Err(e) => rows.push(vec![
                        format!("{kind}: peak memory at {} triangles", step.triangles),
                        format!("not measured ({e})"),
                        "n/a".into(),
                    ]),
                }
            }
        }
        format!(
            "### Targets\n\n{}",
            table(&["target", "measured", "status"], &rows)
        )
    }
}
