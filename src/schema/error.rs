//! One invalid field of a request, `{field, message}`: the validator's verdict, the `errors`
//! of an RFC 9457 problem body and the stored error of a failed job are all this one type, so
//! a field is named the same way wherever a user meets it.

use super::ranges::{Scope, RANGES};

/// One invalid field: its path in the request and what is wrong with it. The workspace's one
/// `{field, message}` type: the engine's `DesignError` and the calibration's errors are it too.
pub use wetclutch_field_error::FieldError;

/// Names the field of a serde error (type mismatch, unknown field, missing value). For an
/// unknown field the path points at its parent, so the field's own name is appended.
pub fn serde_field_error(
    prefix: &str,
    e: &serde_path_to_error::Error<serde_json::Error>,
) -> FieldError {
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
    FieldError::new(path.clone(), in_api_words(&msg, &path)).prefixed(prefix)
}

/// How an integer field at `path` is described: its validated range when it has one, else
/// the sign the type admits.
fn integer_words(path: &str, expected: &str) -> Option<String> {
    if !matches!(expected, "u8" | "u16" | "u32" | "u64" | "usize") {
        return None;
    }
    // The design's counts, wherever the design sits in the request (`design.grooves.count`):
    // a type error names the validated range rather than the integer type's (`grooves.count`
    // is 1–200, not 0–4294967295).
    let known = RANGES.iter().find(|r| {
        r.scope == Scope::Design
            && r.integer
            && (path == r.path || path.ends_with(&format!(".{}", r.path)))
    });
    Some(match known {
        Some(r) => format!("an integer from {} to {}", r.min(), r.max()),
        None => "a non-negative integer".into(),
    })
}

/// serde's wording of a type or value error (`invalid type: string "0.2", expected f64`) in
/// the API's words (`must be a number, not a string ("0.2")`), an integer field's range its
/// own (see [`integer_words`]). Other messages pass unchanged.
fn in_api_words(msg: &str, path: &str) -> String {
    let expected_words =
        |expected: &str| integer_words(path, expected).unwrap_or_else(|| expected_words(expected));
    if let Some((got, expected)) = msg
        .strip_prefix("invalid type: ")
        .and_then(|rest| rest.split_once(", expected "))
    {
        return format!(
            "must be {}, not {}",
            expected_words(expected),
            got_words(got)
        );
    }
    if let Some((got, expected)) = msg
        .strip_prefix("invalid value: ")
        .and_then(|rest| rest.split_once(", expected "))
    {
        return format!(
            "must be {} (got {})",
            expected_words(expected),
            got_words(got)
        );
    }
    if let Some((got, expected)) = msg
        .strip_prefix("invalid length ")
        .and_then(|rest| rest.split_once(", expected "))
    {
        return format!("must be {} (got {got} values)", expected_words(expected));
    }
    if let Some((got, expected)) = msg
        .strip_prefix("unknown variant ")
        .and_then(|rest| rest.split_once(", expected "))
    {
        return format!("must be {} (got {got})", expected.replace('`', ""));
    }
    msg.to_string()
}

/// What serde expected, as a user would say it.
fn expected_words(expected: &str) -> String {
    match expected {
        "f32" | "f64" => "a number".into(),
        "i8" | "i16" | "i32" | "i64" => "an integer".into(),
        "a map" => "an object".into(),
        "a sequence" => "an array".into(),
        _ if expected.starts_with("struct ") => "an object".into(),
        _ => match expected.strip_prefix("an array of length ") {
            Some(n) => format!("an array of {n} values"),
            None => expected.into(),
        },
    }
}

/// What serde found, as a user would say it.
fn got_words(got: &str) -> String {
    let unquoted = |s: &str| s.trim_matches('`').to_string();
    if let Some(v) = got.strip_prefix("string ") {
        format!("a string ({v})")
    } else if let Some(v) = got
        .strip_prefix("floating point ")
        .or_else(|| got.strip_prefix("integer "))
        .or_else(|| got.strip_prefix("boolean "))
    {
        unquoted(v)
    } else {
        match got {
            "map" => "an object".into(),
            "sequence" => "an array".into(),
            "unit value" => "null".into(),
            other => unquoted(other),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    /// The serde error of parsing `json` as `T`, named and worded as the API answers it.
    fn error_of<T: serde::de::DeserializeOwned + std::fmt::Debug>(json: &str) -> FieldError {
        let de = &mut serde_json::Deserializer::from_str(json);
        let e = serde_path_to_error::deserialize::<_, T>(de).unwrap_err();
        serde_field_error("", &e)
    }

    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct Sample {
        speed: Option<f64>,
        count: Option<u32>,
        offsets: Option<[f64; 4]>,
        mode: Option<Mode>,
        nested: Option<Nested>,
    }

    #[derive(Debug, Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Mode {
        Surrogate,
        Direct,
    }

    #[derive(Debug, Deserialize)]
    #[allow(dead_code)]
    struct Nested {
        x: f64,
    }

    #[test]
    fn type_errors_say_what_the_field_must_be() {
        let e = error_of::<Sample>(r#"{"speed": "0.2"}"#);
        assert_eq!(e.field, "speed");
        assert_eq!(e.message, r#"must be a number, not a string ("0.2")"#);
        let e = error_of::<Sample>(r#"{"count": 1.5}"#);
        assert_eq!(e.message, "must be a non-negative integer, not 1.5");
        let e = error_of::<Sample>(r#"{"nested": 5}"#);
        assert_eq!(e.message, "must be an object, not 5");
    }

    #[test]
    fn value_errors_name_the_value_and_the_range() {
        let e = error_of::<Sample>(r#"{"count": -1}"#);
        assert_eq!(e.message, "must be a non-negative integer (got -1)");
        let e = error_of::<Sample>(r#"{"offsets": [1, 2, 3]}"#);
        assert_eq!(e.message, "must be an array of 4 values (got 3 values)");
        let e = error_of::<Sample>(r#"{"mode": "fast"}"#);
        assert_eq!(e.field, "mode");
        assert_eq!(e.message, "must be surrogate or direct (got `fast`)");
    }

    #[test]
    fn a_design_integer_names_its_validated_range() {
        let e = error_of::<crate::schema::DesignSpec>(r#"{"grooves": {"count": 1.5}}"#);
        assert_eq!(e.field, "grooves.count");
        assert_eq!(e.message, "must be an integer from 1 to 200, not 1.5");
        let e = error_of::<crate::schema::DesignSpec>(r#"{"model": {"strips": -3}}"#);
        assert_eq!(e.message, "must be an integer from 4 to 720 (got -3)");
    }

    #[test]
    fn no_serde_type_names_leak() {
        for json in [
            r#"{"speed": true}"#,
            r#"{"count": "x"}"#,
            r#"{"nested": {"x": null}}"#,
            r#"{"offsets": "x"}"#,
        ] {
            let e = error_of::<Sample>(json);
            for word in ["f64", "u32", "struct", "sequence", "invalid type"] {
                assert!(!e.message.contains(word), "{json}: {}", e.message);
            }
        }
    }
}
