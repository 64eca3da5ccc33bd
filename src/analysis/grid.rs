//! An evenly spaced range typed as `MIN:MAX:N` on the command line.

use std::str::FromStr;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    pub min: f64,
    pub max: f64,
    pub points: usize,
}

impl Grid {
    pub fn new(min: f64, max: f64, points: usize) -> Self {
        Self { min, max, points }
    }

    /// The `i`-th point; the first is `min`, the last `max`.
    pub fn at(&self, i: usize) -> f64 {
        if self.points <= 1 {
            return self.min;
        }
        self.min + (self.max - self.min) * i as f64 / (self.points - 1) as f64
    }

    pub fn values(&self) -> impl Iterator<Item = f64> + '_ {
        (0..self.points).map(|i| self.at(i))
    }
}

impl FromStr for Grid {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = text.split(':').collect();
        let [min, max, points] = parts.as_slice() else {
            return Err(format!("`{text}` is not MIN:MAX:N (for example 0.5:6:200)"));
        };
        let number = |s: &str, what: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{what} `{s}` in `{text}` is not a finite number"))
        };
        let min = number(min, "MIN")?;
        let max = number(max, "MAX")?;
        let points: usize = points
            .trim()
            .parse()
            .map_err(|_| format!("N `{points}` in `{text}` is not a whole number"))?;
        if points < 2 {
            return Err(format!("N in `{text}` must be at least 2"));
        }
        if max <= min {
            return Err(format!("MAX must be greater than MIN in `{text}`"));
        }
        Ok(Self { min, max, points })
    }
}
