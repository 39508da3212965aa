//! Where a request's design comes from: inline, a stored design's id, or a preset (at most one;
//! none means the reference design). The choice is validated here; looking a stored id up is
//! the store's business, done by the API before the request is normalised.

use super::{DesignSpec, FieldError, Preset};

/// The design fields of a request, checked for exclusivity.
#[derive(Debug, Clone, PartialEq)]
pub enum DesignSource {
    Inline(Box<DesignSpec>),
    Stored(String),
    Preset(Preset),
    /// None given: the reference design of docs/model.md §8.
    Reference,
}

impl DesignSource {
    /// At most one of `design`, `design_id`, `preset`; every one given is named when there are
    /// several.
    pub fn from_fields(
        design: Option<DesignSpec>,
        design_id: Option<String>,
        preset: Option<Preset>,
    ) -> Result<Self, Vec<FieldError>> {
        let given: Vec<&str> = [
            ("design", design.is_some()),
            ("design_id", design_id.is_some()),
            ("preset", preset.is_some()),
        ]
        .into_iter()
        .filter_map(|(name, given)| given.then_some(name))
        .collect();
        if given.len() > 1 {
            return Err(given
                .iter()
                .map(|n| FieldError::new(*n, "give only one of design, design_id and preset"))
                .collect());
        }
        Ok(match (design, design_id, preset) {
            (Some(d), _, _) => DesignSource::Inline(Box::new(d)),
            (_, Some(id), _) => DesignSource::Stored(id),
            (_, _, Some(p)) => DesignSource::Preset(p),
            _ => DesignSource::Reference,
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

impl ResolvedDesign {
    /// The design of a source that needs no lookup; `None` for [`DesignSource::Stored`].
    pub fn without_lookup(source: DesignSource) -> Option<Self> {
        let (design, preset) = match source {
            DesignSource::Inline(d) => (*d, None),
            DesignSource::Preset(p) => (p.design(), Some(p)),
            DesignSource::Reference => (DesignSpec::default(), None),
            DesignSource::Stored(_) => return None,
        };
        Some(Self {
            design,
            design_id: None,
            preset,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn none_given_is_the_reference_design() {
        let s = DesignSource::from_fields(None, None, None).unwrap();
        assert_eq!(s, DesignSource::Reference);
        let r = ResolvedDesign::without_lookup(s).unwrap();
        assert_eq!(r.design, Preset::Radial.design());
    }

    #[test]
    fn two_given_names_both() {
        let e =
            DesignSource::from_fields(None, Some("x".into()), Some(Preset::Smooth)).unwrap_err();
        let fields: Vec<&str> = e.iter().map(|f| f.field.as_str()).collect();
        assert_eq!(fields, ["design_id", "preset"]);
    }

    #[test]
    fn a_stored_id_needs_a_lookup() {
        let s = DesignSource::from_fields(None, Some("d1".into()), None).unwrap();
        assert_eq!(ResolvedDesign::without_lookup(s), None);
    }
}
