//! One invalid field of a request or a design, `{field, message}`.
//!
//! The engine rejects a design whose formulas break, the calibration rejects an experiment, the
//! service's validator rejects a request; the user meets each as the same pair in an RFC 9457
//! problem body, a failed job or the CLI. One type for all of them means a field is named the
//! same way wherever it is met, and no conversion between look-alikes can drop or rename a part.
//! It has no dependencies beyond `thiserror` unless a crate asks for serde or the OpenAPI schema.

/// One invalid field: its path and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "schema", derive(utoipa::ToSchema))]
#[error("{field}: {message}")]
pub struct FieldError {
    /// Path of the field, e.g. `design.geometry.outer_radius_mm` or
    /// `experiments[1].measurements[3].speed_rpm`.
    pub field: String,
    /// Why the value is rejected, e.g. `must be greater than geometry.inner_radius_mm`.
    pub message: String,
}

impl FieldError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }

    /// The same error with `prefix` in front of the field: `prefix.field`, or `prefix[i]…` for
    /// an index path, or the prefix alone for an error of the whole value. A design's errors
    /// become `design.…` in an API request this way.
    pub fn prefixed(mut self, prefix: &str) -> Self {
        if !prefix.is_empty() {
            self.field = if self.field.is_empty() {
                prefix.to_string()
            } else if self.field.starts_with('[') {
                format!("{prefix}{}", self.field)
            } else {
                format!("{prefix}.{}", self.field)
            };
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn prefix_joins_a_field_an_index_and_the_whole_value() {
        let f = |field: &str| FieldError::new(field, "m").prefixed("design").field;
        assert_eq!(f("geometry.clearance_mm"), "design.geometry.clearance_mm");
        assert_eq!(f("[2].speed_rpm"), "design[2].speed_rpm");
        assert_eq!(f(""), "design");
        assert_eq!(
            FieldError::new("a", "m").prefixed("").field,
            "a",
            "an empty prefix leaves the path"
        );
    }

    #[test]
    fn displays_as_field_colon_message() {
        let e = FieldError::new("grooves.width_mm", "must be positive");
        assert_eq!(e.to_string(), "grooves.width_mm: must be positive");
    }
}
