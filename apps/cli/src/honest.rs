//! Honest output: no NaN, infinity or `null` reaches a file or a table unless the format
//! documents it for that field.

use crate::Failure;
use serde_json::Value;

/// Checks that every number of `value` is finite, i.e. that serde wrote no `null` for a
/// NaN or an infinity, except at keys listed in `nullable` (documented as optional; an
/// array at such a key may hold nulls, its numbers are still checked).
/// `what` names the output in the message (exit 1: the request was valid, but its result
/// is not representable).
pub fn check_json(value: &Value, what: &str, nullable: &[&str]) -> Result<(), Failure> {
    fn walk(v: &Value, path: &mut String, nullable: &[&str]) -> Option<String> {
        match v {
            Value::Null => Some(path.clone()),
            Value::Object(map) => map.iter().find_map(|(k, x)| {
                if x.is_null() && nullable.contains(&k.as_str()) {
                    return None;
                }
                // a nullable array (`[low, null]`) may hold nulls; its numbers are checked
                if let (Value::Array(items), true) = (x, nullable.contains(&k.as_str())) {
                    let len = path.len();
                    if !path.is_empty() {
                        path.push('.');
                    }
                    path.push_str(k);
                    let r = items.iter().enumerate().find_map(|(i, y)| {
                        if y.is_null() {
                            return None;
                        }
                        let l = path.len();
                        path.push_str(&format!("[{i}]"));
                        let r = walk(y, path, nullable);
                        path.truncate(l);
                        r
                    });
                    path.truncate(len);
                    return r;
                }
                let len = path.len();
                if !path.is_empty() {
                    path.push('.');
                }
                path.push_str(k);
                let r = walk(x, path, nullable);
                path.truncate(len);
                r
            }),
            Value::Array(items) => items.iter().enumerate().find_map(|(i, x)| {
                let len = path.len();
                path.push_str(&format!("[{i}]"));
                let r = walk(x, path, nullable);
                path.truncate(len);
                r
            }),
            _ => None,
        }
    }
    match walk(value, &mut String::new(), nullable) {
        None => Ok(()),
        Some(path) => Err(Failure {
            code: 1,
            message: format!(
                "{what}: {path} is not a finite number (it overflows or is undefined in f64); nothing was written"
            ),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::check_json;

    #[test]
    fn nulls_are_named_by_their_path() {
        let v = serde_json::json!({"a": [1.0, f64::INFINITY], "message": null});
        let e = check_json(&v, "x", &["message"]).err().unwrap();
        assert!(e.message.contains("a[1]"), "{}", e.message);
        assert!(check_json(&serde_json::json!({"message": null}), "x", &["message"]).is_ok());
        let range = serde_json::json!({"r": [0.5, null]});
        assert!(check_json(&range, "x", &["r"]).is_ok());
        assert!(check_json(&range, "x", &[]).is_err());
        let e = check_json(
            &serde_json::json!({"r": [f64::NAN, null, [1.0, null]]}),
            "x",
            &["r"],
        );
        assert!(e.is_err());
    }
}
