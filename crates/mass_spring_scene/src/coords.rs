//! A vector in a scene file: a parenthesised tuple of `dimension` numbers — `(x)`, `(x, y)`,
//! `(x, y, z)` — read whatever its length, so that a wrong length is reported by name.

use core::fmt;

use bevy_mass_spring_physics::PhysicsVector;
use serde::de::{self, SeqAccess, Visitor};
use serde::ser::SerializeTuple;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The coordinates as written.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Coords(pub Vec<f32>);

impl Coords {
    /// The vector in dimension `V` (its first `V::DIM` numbers; missing ones are 0). A validated
    /// file has exactly `V::DIM`, all finite.
    pub fn to_vector<V: PhysicsVector>(&self) -> V {
        let mut v = [0.0_f32; 3];
        for (d, x) in self.0.iter().take(3).enumerate() {
            v[d] = *x;
        }
        V::from_vec3(v.into())
    }
}

impl Serialize for Coords {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut t = s.serialize_tuple(self.0.len())?;
        for v in &self.0 {
            t.serialize_element(v)?;
        }
        t.end()
    }
}

impl<'de> Deserialize<'de> for Coords {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Coords;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a vector: a tuple of 1 to 3 numbers such as (0.0, 1.5)")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Coords, A::Error> {
                let mut out = Vec::new();
                while let Some(v) = seq.next_element::<f32>()? {
                    out.push(v);
                }
                Ok(Coords(out))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<Coords, E> {
                Ok(Coords(vec![v as f32]))
            }
        }
        d.deserialize_any(V)
    }
}
