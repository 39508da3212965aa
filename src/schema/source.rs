//! Where a request's design comes from: inline, a stored design's id, a preset, or a preset
//! with a partial design laid over it (none means the reference design). The choice is
//! validated here; looking a stored id up is the store's business, done by the API before the
//! request is normalised.

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::{serde_field_error, DesignSpec, FieldError, Preset};

/// A `design` as sent: only the fields given, so that they can be laid over a preset (or, with
/// no preset, over the reference design of docs/model.md §8). Its OpenAPI schema is
/// [`DesignSpec`]'s.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct DesignPatch(Map<String, Value>);

impl DesignPatch {
    /// `base` with the given fields laid over it: objects are merged field by field, every
    /// other value (numbers, arrays, `null`, a profile name) replaces the base's. Errors are
    /// named by their path under `design`.
    pub fn over(&self, base: &DesignSpec) -> Result<DesignSpec, Vec<FieldError>> {
        let mut merged = serde_json::to_value(base)
            .map_err(|e| vec![FieldError::new("design", format!("cannot be encoded: {e}"))])?;
        lay_over(&mut merged, &Value::Object(self.0.clone()));
        serde_path_to_error::deserialize(merged).map_err(|e| vec![serde_field_error("design", &e)])
    }
}

impl From<&DesignSpec> for DesignPatch {
    /// A patch that gives every field of `design`.
    fn from(design: &DesignSpec) -> Self {
        match serde_json::to_value(design) {
            Ok(Value::Object(map)) => DesignPatch(map),
            _ => DesignPatch::default(),
        }
    }
}

fn lay_over(base: &mut Value, patch: &Value) {
    match (base, patch) {
        (Value::Object(base), Value::Object(patch)) => {
            for (key, value) in patch {
                match base.get_mut(key) {
                    Some(slot) => lay_over(slot, value),
                    None => {
                        base.insert(key.clone(), value.clone());
                    }
                }
            }
        }
        (slot, value) => *slot = value.clone(),
    }
}

/// What a request's design is laid over: a stored design, a preset or the reference design.
#[derive(Debug, Clone, PartialEq)]
pub enum DesignBase {
    Stored(String),
    Preset(Preset),
    /// None given: the reference design of docs/model.md §8.
    Reference,
}

/// The design fields of a request: a base and, optionally, the fields laid over it.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignSource {
    pub base: DesignBase,
    pub patch: Option<DesignPatch>,
}

impl DesignSource {
    /// `design_id` or `preset` (at most one; both are named when both are given) as the base,
    /// and `design` laid over it.
    pub fn from_fields(
        design: Option<DesignPatch>,
        design_id: Option<String>,
        preset: Option<Preset>,
    ) -> Result<Self, Vec<FieldError>> {
        let base = match (design_id, preset) {
            (Some(_), Some(_)) => {
                return Err(["design_id", "preset"]
                    .into_iter()
                    .map(|n| FieldError::new(n, "give at most one of design_id and preset"))
                    .collect())
            }
            (Some(id), None) => DesignBase::Stored(id),
            (None, Some(p)) => DesignBase::Preset(p),
            (None, None) => DesignBase::Reference,
        };
        Ok(Self {
            base,
            patch: design,
        })
    }

    /// The id of the stored base design, which the caller looks up.
    pub fn stored_id(&self) -> Option<&str> {
        match &self.base {
            DesignBase::Stored(id) => Some(id),
            _ => None,
        }
    }

    /// The resolved design over `stored` (the stored base design, when there is one).
    pub fn resolve(self, stored: Option<DesignSpec>) -> Result<ResolvedDesign, Vec<FieldError>> {
        let (base, design_id, preset) = match self.base {
            DesignBase::Stored(id) => match stored {
                Some(d) => (d, Some(id), None),
                None => {
                    return Err(vec![FieldError::new(
                        "design_id",
                        format!("no stored design has id `{id}`"),
                    )])
                }
            },
            DesignBase::Preset(p) => (p.design(), None, Some(p)),
            DesignBase::Reference => (DesignSpec::default(), None, None),
        };
        let design = match &self.patch {
            Some(patch) => patch.over(&base)?,
            None => base,
        };
        Ok(ResolvedDesign {
            design,
            design_id,
            preset,
        })
    }
}

/// A request's design once resolved: the design with every default filled in, and where it
/// came from (kept in the stored request for audit).
#[derive(Debug, Clone, PartialEq)]
pub struct ResolvedDesign {
    pub design: DesignSpec,
    pub design_id: Option<String>,
    pub preset: Option<Preset>,
}

#[cfg(test)]
mod tests {
    use super::super::GroovesSpec;
    use super::*;

    /// The design of a request without a stored base.
    fn resolved(
        design: Option<DesignPatch>,
        preset: Option<Preset>,
    ) -> Result<ResolvedDesign, Vec<FieldError>> {
        DesignSource::from_fields(design, None, preset)?.resolve(None)
    }

    #[test]
    fn none_given_is_the_reference_design() {
        let r = resolved(None, None).unwrap();
        assert_eq!(r.design, Preset::Radial.design());
        assert_eq!((r.design_id, r.preset), (None, None));
    }

    #[test]
    fn a_stored_id_with_another_source_names_both() {
        let e =
            DesignSource::from_fields(None, Some("x".into()), Some(Preset::Smooth)).unwrap_err();
        let fields: Vec<&str> = e.iter().map(|f| f.field.as_str()).collect();
        assert_eq!(fields, ["design_id", "preset"]);
    }

    fn patch(json: &str) -> DesignPatch {
        serde_json::from_str(json).unwrap()
    }

    #[test]
    fn a_partial_design_is_laid_over_the_preset() {
        let given = patch(r#"{"model": {"strips": 12}, "oil": {"temperature_c": 80}}"#);
        let r = resolved(Some(given), Some(Preset::Spiral70)).unwrap();
        // The expectation is built field by field from the preset, independently of the merge.
        let mut expected = Preset::Spiral70.design();
        expected.model.strips = 12;
        expected.oil.temperature_c = 80.0;
        assert_eq!(r.design, expected);
        assert_eq!(r.preset, Some(Preset::Spiral70));
    }

    #[test]
    fn grooves_over_the_smooth_preset_start_from_the_reference_grooves() {
        let given = patch(r#"{"grooves": {"count": 6}}"#);
        let r = resolved(Some(given), Some(Preset::Smooth)).unwrap();
        let grooves = r.design.grooves.unwrap();
        assert_eq!(grooves.count, 6);
        assert_eq!(grooves.depth_mm, GroovesSpec::default().depth_mm);
    }

    #[test]
    fn null_grooves_over_a_grooved_preset_is_smooth() {
        let given = patch(r#"{"grooves": null}"#);
        let r = resolved(Some(given), Some(Preset::Radial)).unwrap();
        assert_eq!(r.design, Preset::Smooth.design());
    }

    #[test]
    fn a_complete_design_is_itself_whatever_the_preset() {
        let mut design = Preset::Smooth.design();
        design.geometry.clearance_mm = 0.3;
        let r = resolved(Some(DesignPatch::from(&design)), Some(Preset::Spiral70)).unwrap();
        assert_eq!(r.design, design);
    }

    #[test]
    fn errors_of_the_laid_over_design_are_named_under_design() {
        let given = patch(r#"{"model": {"strips": "many"}, "geometry": {"outer": 1}}"#);
        let e = resolved(Some(given), Some(Preset::Radial)).unwrap_err();
        assert_eq!(e.len(), 1);
        assert!(e[0].field.starts_with("design."), "{}", e[0]);
    }

    #[test]
    fn a_partial_design_is_laid_over_the_stored_design() {
        let mut stored = Preset::Smooth.design();
        stored.geometry.friction_plates = 5;
        let given = patch(r#"{"operation": {"supply_flow_l_min": 3}}"#);
        let s = DesignSource::from_fields(Some(given), Some("d1".into()), None).unwrap();
        assert_eq!(s.stored_id(), Some("d1"));
        let r = s.resolve(Some(stored.clone())).unwrap();
        let mut expected = stored;
        expected.operation.supply_flow_l_min = 3.0;
        assert_eq!(r.design, expected);
        assert_eq!(r.design_id.as_deref(), Some("d1"));
    }

    #[test]
    fn an_unknown_stored_id_is_an_invalid_design_id() {
        let s = DesignSource::from_fields(None, Some("d1".into()), None).unwrap();
        let e = s.resolve(None).unwrap_err();
        assert_eq!(e[0].field, "design_id");
    }
}
