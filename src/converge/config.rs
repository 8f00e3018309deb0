//! What a curve of the study measures: a render configuration, strategy × sampler ×
//! roulette × path loop, written `STRATEGY[/SAMPLER[/ROULETTE[/LOOP]]]` on the command
//! line.

use crate::integrator::{PathLoop, Roulette, Strategy};
use crate::render::RenderSettings;
use crate::sampler::SamplerKind;
use std::fmt;
use std::str::FromStr;

/// One configuration of the renderer: the four knobs of [`RenderSettings`] the study
/// compares (the others keep their defaults).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Config {
    /// The light-finding strategy.
    pub strategy: Strategy,
    /// The sample generator.
    pub sampler: SamplerKind,
    /// How Russian roulette ends paths.
    pub roulette: Roulette,
    /// The path loop that renders it (the same image in expectation; compared for time).
    pub path_loop: PathLoop,
}

impl Config {
    /// The chapter's implicit path tracer: independent samples, roulette 0.8. The
    /// equal-quality baseline when it is measured.
    pub const CHAPTER_IMPLICIT: Config = Config {
        strategy: Strategy::Implicit,
        sampler: SamplerKind::Independent,
        roulette: Roulette::Chapter,
        path_loop: PathLoop::Wavefront,
    };

    /// The chapter's explicit path tracer: independent samples, roulette 0.8.
    pub const CHAPTER_EXPLICIT: Config = Config {
        strategy: Strategy::Explicit,
        sampler: SamplerKind::Independent,
        roulette: Roulette::Chapter,
        path_loop: PathLoop::Wavefront,
    };

    /// `strategy` with the render defaults of [`RenderSettings::new`] for the rest.
    pub fn new(strategy: Strategy) -> Config {
        let defaults = RenderSettings::new(strategy, None, 0);
        Config {
            strategy,
            sampler: defaults.sampler,
            roulette: defaults.roulette,
            path_loop: defaults.path_loop,
        }
    }

    /// Render settings of this configuration.
    pub fn settings(self, max_passes: Option<u32>, seed: u64) -> RenderSettings {
        let mut s = RenderSettings::new(self.strategy, max_passes, seed);
        s.sampler = self.sampler;
        s.roulette = self.roulette;
        s.path_loop = self.path_loop;
        s
    }
}

/// `strategy/sampler/roulette`, always those three parts, and `/loop` after them when
/// the loop is not the default (wavefront).
impl fmt::Display for Config {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let path_loop = if self.path_loop == PathLoop::default() {
            String::new()
        } else {
            format!("/{}", self.path_loop)
        };
        // Padding and alignment apply to the whole label (report tables).
        f.pad(&format!(
            "{}/{}/{}{path_loop}",
            self.strategy, self.sampler, self.roulette
        ))
    }
}

/// `STRATEGY[/SAMPLER[/ROULETTE[/LOOP]]]`; omitted parts take the render defaults
/// ([`Config::new`]). Spaces around the parts are ignored. The error is one line.
impl FromStr for Config {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let parts: Vec<&str> = s.split('/').map(str::trim).collect();
        let form =
            "a config is STRATEGY[/SAMPLER[/ROULETTE[/LOOP]]], e.g. mis/independent/chapter/scalar";
        if parts.len() > 4 {
            return Err(format!("too many parts; {form}"));
        }
        let strategy: Strategy = parts[0].parse()?;
        let mut config = Config::new(strategy);
        if let Some(p) = parts.get(1) {
            config.sampler = p.parse()?;
        }
        if let Some(p) = parts.get(2) {
            config.roulette = p.parse()?;
        }
        if let Some(p) = parts.get(3) {
            config.path_loop = p.parse()?;
        }
        Ok(config)
    }
}

/// The configurations in the order given, each once.
pub fn dedup(list: &[Config]) -> Vec<Config> {
    let mut out: Vec<Config> = Vec::with_capacity(list.len());
    for &c in list {
        if !out.contains(&c) {
            out.push(c);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(s: &str) -> Result<Config, String> {
        s.parse()
    }

    #[test]
    fn omitted_parts_take_the_render_defaults() {
        let mis = parse("mis").unwrap();
        assert_eq!(mis, Config::new(Strategy::Mis));
        assert_eq!(
            (mis.sampler, mis.roulette),
            (SamplerKind::Sobol, Roulette::Throughput)
        );
        let e = parse("explicit/independent").unwrap();
        assert_eq!(e, Config::CHAPTER_EXPLICIT);
        let i = parse("implicit").unwrap();
        assert_eq!(
            (i.strategy, i.sampler, i.roulette),
            (Strategy::Implicit, SamplerKind::Sobol, Roulette::Chapter)
        );
        let full = parse(" mis / independent / chapter ").unwrap();
        assert_eq!(
            (full.strategy, full.sampler, full.roulette),
            (Strategy::Mis, SamplerKind::Independent, Roulette::Chapter)
        );
    }

    #[test]
    fn the_label_is_always_all_three_parts_and_parses_back() {
        assert_eq!(parse("mis").unwrap().to_string(), "mis/sobol/throughput");
        assert_eq!(parse("mis/sobol/throughput/wavefront"), parse("mis"));
        let scalar = parse("mis/sobol/throughput/scalar").unwrap();
        assert_eq!(scalar.path_loop, PathLoop::Scalar);
        assert_eq!(scalar.to_string(), "mis/sobol/throughput/scalar");
        assert_eq!(
            parse("explicit/independent").unwrap().to_string(),
            "explicit/independent/chapter"
        );
        for s in Strategy::ALL {
            for k in SamplerKind::ALL {
                for r in Roulette::ALL {
                    for path_loop in [PathLoop::Wavefront, PathLoop::Scalar] {
                        let c = Config {
                            strategy: s,
                            sampler: k,
                            roulette: r,
                            path_loop,
                        };
                        assert_eq!(parse(&c.to_string()), Ok(c));
                    }
                }
            }
        }
        assert_eq!(
            format!("{:>22}|", Config::new(Strategy::Mis)),
            "  mis/sobol/throughput|"
        );
    }

    #[test]
    fn bad_entries_are_refused_in_one_line_with_the_accepted_values() {
        for (entry, wanted) in [
            ("bdpt", "expected implicit, explicit or mis"),
            ("", "expected implicit, explicit or mis"),
            ("mis/halton", "expected sobol or independent"),
            ("mis//chapter", "expected sobol or independent"),
            ("mis/sobol/always", "expected throughput or chapter"),
            ("mis/sobol/chapter/x", "expected wavefront or scalar"),
            (
                "mis/sobol/chapter/scalar/x",
                "STRATEGY[/SAMPLER[/ROULETTE[/LOOP]]]",
            ),
            ("MIS", "expected implicit, explicit or mis"),
        ] {
            let e = parse(entry).unwrap_err();
            assert!(e.contains(wanted), "{entry:?}: {e}");
            assert!(!e.contains('\n'), "{entry:?}: {e}");
        }
    }

    #[test]
    fn duplicates_are_removed_in_order() {
        let list: Vec<Config> = ["mis", "implicit", "mis/sobol/throughput", "implicit/sobol"]
            .iter()
            .map(|s| parse(s).unwrap())
            .collect();
        assert_eq!(dedup(&list), vec![list[0], list[1]]);
    }
}
