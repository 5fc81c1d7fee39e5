//! Numbers in `solution.json`: JSON has no NaN, so a value that could not
//! be computed is written as null and read back as NaN.

use serde::{Deserialize, Deserializer, Serialize, Serializer};

fn from_nullable(v: Vec<Option<f64>>) -> Vec<f64> {
    v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect()
}

fn to_nullable(v: &[f64]) -> Vec<Option<f64>> {
    v.iter()
        .map(|x| if x.is_finite() { Some(*x) } else { None })
        .collect()
}

/// An `f64` that is null where it is not finite (the plain numbers that
/// can be: sums and extremes over a solution's nodes, residuals at a
/// point the model cannot evaluate).
pub mod number {
    use super::*;

    pub fn serialize<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        v.is_finite().then_some(*v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Option::<f64>::deserialize(d).map(|x| x.unwrap_or(f64::NAN))
    }
}

/// A `Vec<f64>` whose non-finite values are null.
pub mod vec {
    use super::*;

    pub fn serialize<S: Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
        to_nullable(v).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
        Vec::<Option<f64>>::deserialize(d).map(from_nullable)
    }
}

/// An optional `Vec<f64>` whose non-finite values are null.
pub mod option {
    use super::*;

    pub fn serialize<S: Serializer>(v: &Option<Vec<f64>>, s: S) -> Result<S::Ok, S::Error> {
        v.as_deref().map(to_nullable).serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Vec<f64>>, D::Error> {
        Option::<Vec<Option<f64>>>::deserialize(d).map(|v| v.map(from_nullable))
    }
}

/// Per-joint (or per-muscle) `Vec<f64>` series whose non-finite values are null.
pub mod named {
    use super::*;
    use indexmap::IndexMap;

    pub fn serialize<S: Serializer>(
        v: &IndexMap<String, Vec<f64>>,
        s: S,
    ) -> Result<S::Ok, S::Error> {
        let m: IndexMap<&String, Vec<Option<f64>>> =
            v.iter().map(|(k, x)| (k, to_nullable(x))).collect();
        m.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<IndexMap<String, Vec<f64>>, D::Error> {
        IndexMap::<String, Vec<Option<f64>>>::deserialize(d)
            .map(|m| m.into_iter().map(|(k, v)| (k, from_nullable(v))).collect())
    }
}
