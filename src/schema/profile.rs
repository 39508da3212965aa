//! The initial groove profile θ⁰(r) of docs/model.md §2 in the design schema: `"radial"`,
//! `"spiral70"`, or a general curve `[[r_mm, theta_deg], …]`.

use serde::de::{self, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use utoipa::openapi::schema::{ArrayBuilder, ObjectBuilder, OneOfBuilder, Schema, Type};
use utoipa::openapi::RefOr;

/// `"radial"` (θ⁰ ≡ 0), `"spiral70"` (the 70° log spiral) or a list of `[r_mm, theta_deg]` nodes.
#[derive(Debug, Clone, PartialEq, Default)]
pub enum InitialProfileSpec {
    #[default]
    Radial,
    Spiral70,
    /// General curve nodes: radius [mm] and angle [deg]; r strictly increasing, covering [r_g, r_o].
    Nodes(Vec<[f64; 2]>),
}

impl Serialize for InitialProfileSpec {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        match self {
            InitialProfileSpec::Radial => s.serialize_str("radial"),
            InitialProfileSpec::Spiral70 => s.serialize_str("spiral70"),
            InitialProfileSpec::Nodes(nodes) => nodes.serialize(s),
        }
    }
}

impl<'de> Deserialize<'de> for InitialProfileSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = InitialProfileSpec;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str(r#""radial", "spiral70" or a list of [r_mm, theta_deg] nodes"#)
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
                match v {
                    "radial" => Ok(InitialProfileSpec::Radial),
                    "spiral70" => Ok(InitialProfileSpec::Spiral70),
                    other => Err(E::invalid_value(de::Unexpected::Str(other), &self)),
                }
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Self::Value, A::Error> {
                let mut nodes = Vec::with_capacity(seq.size_hint().unwrap_or(0).min(1024));
                while let Some(node) = seq.next_element::<[f64; 2]>()? {
                    nodes.push(node);
                }
                Ok(InitialProfileSpec::Nodes(nodes))
            }
        }
        d.deserialize_any(V)
    }
}

impl utoipa::PartialSchema for InitialProfileSpec {
    fn schema() -> RefOr<Schema> {
        let named = ObjectBuilder::new()
            .schema_type(Type::String)
            .enum_values(Some(["radial", "spiral70"]))
            .description(Some("A named initial profile"));
        let node = ArrayBuilder::new()
            .items(ObjectBuilder::new().schema_type(Type::Number))
            .min_items(Some(2))
            .max_items(Some(2))
            .description(Some("[r_mm, theta_deg]"));
        let nodes = ArrayBuilder::new()
            .items(node)
            .min_items(Some(2))
            .description(Some("General curve: [r_mm, theta_deg] nodes, r strictly increasing, covering the grooved band"));
        OneOfBuilder::new()
            .item(named)
            .item(nodes)
            .description(Some("Initial groove profile θ⁰(r) (docs/model.md §2)"))
            .into()
    }
}

impl utoipa::ToSchema for InitialProfileSpec {}
