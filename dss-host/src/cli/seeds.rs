//! `dss run --seeds`: the seed list (`1..8`, `1,3,5`) and the spread of the outcome over the
//! seeds (mean, min-max, standard deviation).

use crate::metrics::RunResult;

/// The seeds of `--seeds`, in order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SeedList(pub Vec<u64>);

/// Reads a seed list: `a..b` (every seed from `a` to `b`, both included; also `a..=b`), or
/// seeds separated by commas (`1,3,5`), or one seed.
pub(super) fn parse_seeds(arg: &str) -> Result<SeedList, String> {
    let number = |s: &str| {
        s.trim()
            .parse::<u64>()
            .map_err(|_| format!("`{s}` is not a seed (an unsigned integer)"))
    };
    let seeds = if let Some((a, b)) = arg.split_once("..") {
        let (a, b) = (number(a)?, number(b.strip_prefix('=').unwrap_or(b))?);
        if a > b {
            return Err(format!("`{arg}`: the range is empty ({a} > {b})"));
        }
        (a..=b).collect()
    } else {
        arg.split(',').map(number).collect::<Result<Vec<_>, _>>()?
    };
    Ok(SeedList(seeds))
}

/// Mean, least, greatest and sample standard deviation (0 for one value) of some values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Spread {
    pub mean: f64,
    pub min: f64,
    pub max: f64,
    pub std: f64,
}

impl Spread {
    /// Of `values` (not empty).
    pub fn of(values: &[f64]) -> Self {
        let n = values.len().max(1) as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = if values.len() > 1 {
            values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)
        } else {
            0.0
        };
        Spread {
            mean,
            min: values.iter().copied().fold(f64::INFINITY, f64::min),
            max: values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            std: var.sqrt(),
        }
    }

    /// `mean M (min A, max B, std S)`, each with `digits` decimals.
    fn show(&self, digits: usize) -> String {
        format!(
            "mean {:.d$} (min {:.d$}, max {:.d$}, std {:.d$})",
            self.mean,
            self.min,
            self.max,
            self.std,
            d = digits
        )
    }
}

/// The lines over the seeds of `results`: completion and collisions, mean and spread.
pub(super) fn spread_lines(results: &[RunResult]) -> Vec<String> {
    let of = |f: fn(&RunResult) -> f64| Spread::of(&results.iter().map(f).collect::<Vec<_>>());
    let seeds: Vec<String> = results.iter().map(|r| r.seed.to_string()).collect();
    vec![
        format!("over {} seeds ({}):", results.len(), seeds.join(", ")),
        format!("  completion % {}", of(|r| r.completion_percent).show(3)),
        format!(
            "  inter-agent collisions {}",
            of(|r| r.inter_agent_collisions as f64).show(3)
        ),
        format!(
            "  obstacle collisions {}",
            of(|r| r.obstacle_collisions as f64).show(3)
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_lists_and_single_seeds() {
        let seeds = |s: &str| parse_seeds(s).unwrap().0;
        assert_eq!(seeds("1..4"), [1, 2, 3, 4]);
        assert_eq!(seeds("2..=3"), [2, 3]);
        assert_eq!(seeds("5..5"), [5]);
        assert_eq!(seeds("1,3,5"), [1, 3, 5]);
        assert_eq!(seeds("9"), [9]);
        assert!(parse_seeds("4..2").is_err());
        assert!(parse_seeds("1,x").is_err());
        assert!(parse_seeds("-1..2").is_err());
    }

    #[test]
    fn the_spread_of_some_values() {
        let s = Spread::of(&[1.0, 2.0, 3.0, 6.0]);
        assert_eq!((s.mean, s.min, s.max), (3.0, 1.0, 6.0));
        assert!((s.std - (14.0f64 / 3.0).sqrt()).abs() < 1e-12);
        assert_eq!(Spread::of(&[4.0]).std, 0.0);
        assert_eq!(
            Spread::of(&[1.0, 2.0]).show(1),
            "mean 1.5 (min 1.0, max 2.0, std 0.7)"
        );
    }
}
