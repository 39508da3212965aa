//! One invalid field of a request, `{field, message}`: the validator's verdict, the `errors`
//! of an RFC 9457 problem body and the stored error of a failed job are all this one type, so
//! a field is named the same way wherever a user meets it.

use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use wetclutch_engine::DesignError;

/// One invalid field: its path in the request and what is wrong with it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct FieldError {
    /// Path of the field, e.g. `design.geometry.outer_radius_mm`.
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

    /// The same error with `prefix.` in front of the field (`design.` in API requests).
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

    /// Names the field of a serde error (type mismatch, unknown field, missing value). For an
    /// unknown field the path points at its parent, so the field's own name is appended.
    pub fn from_serde_path(
        prefix: &str,
        e: &serde_path_to_error::Error<serde_json::Error>,
    ) -> Self {
        let mut path = e.path().to_string();
        if path == "." {
            path.clear();
        }
        let inner = e.inner();
        let msg = inner.to_string();
        // serde_json appends " at line L column C"; keep the message, the field names the place.
        let msg = match msg.rfind(" at line ") {
            Some(i) => msg[..i].to_string(),
            None => msg,
        };
        if let Some(rest) = msg.strip_prefix("missing field `") {
            if let Some(end) = rest.find('`') {
                let name = &rest[..end];
                let path = if path.is_empty() {
                    name.to_string()
                } else {
                    format!("{path}.{name}")
                };
                return FieldError::new(path, "is required").prefixed(prefix);
            }
        }
        if let Some(rest) = msg.strip_prefix("unknown field `") {
            if let Some(end) = rest.find('`') {
                let name = &rest[..end];
                // Newer serde_path_to_error versions already end the path with the field.
                let ends_with_name = path == name || path.ends_with(&format!(".{name}"));
                if !ends_with_name {
                    path = if path.is_empty() {
                        name.to_string()
                    } else {
                        format!("{path}.{name}")
                    };
                }
                return FieldError::new(path, "unknown field").prefixed(prefix);
            }
        }
        FieldError::new(path, msg).prefixed(prefix)
    }
}

impl std::fmt::Display for FieldError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

/// The engine's verdict on a design, in request terms (`design.…`).
impl From<&DesignError> for FieldError {
    fn from(e: &DesignError) -> Self {
        FieldError::new(e.field.clone(), e.reason.clone()).prefixed("design")
    }
}
