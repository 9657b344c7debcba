//! Where two JSON values first differ, as a readable path (`edges[2].q`).

use serde_json::Value;

/// The first differing field of `a` and `b` in document order: (path, a's value, b's value);
/// `None` when they are equal. Object keys are visited in sorted order.
pub fn first_difference(a: &Value, b: &Value) -> Option<(String, Value, Value)> {
    walk(a, b, String::new())
}

fn walk(a: &Value, b: &Value, path: String) -> Option<(String, Value, Value)> {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            let mut keys: Vec<&String> = x.keys().chain(y.keys()).collect();
            keys.sort();
            keys.dedup();
            keys.into_iter().find_map(|k| {
                let sub = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                match (x.get(k), y.get(k)) {
                    (Some(p), Some(q)) => walk(p, q, sub),
                    (p, q) => Some((sub, p.cloned().unwrap_or(Value::Null), q.cloned().unwrap_or(Value::Null))),
                }
            })
        }
        (Value::Array(x), Value::Array(y)) => {
            let common = x.iter().zip(y).enumerate().find_map(|(i, (p, q))| walk(p, q, format!("{path}[{i}]")));
            common.or_else(|| (x.len() != y.len()).then(|| (format!("{path}.length"), Value::from(x.len()), Value::from(y.len()))))
        }
        _ if a == b => None,
        _ => Some((if path.is_empty() { "(whole record)".into() } else { path }, a.clone(), b.clone())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn names_the_first_differing_leaf() {
        let a = json!({ "id": 3, "edges": [{ "n": 5, "q": 1.0 }, { "n": 2, "q": 7.5 }] });
        let b = json!({ "id": 3, "edges": [{ "n": 5, "q": 1.0 }, { "n": 2, "q": 7.25 }] });
        assert_eq!(first_difference(&a, &b), Some(("edges[1].q".into(), json!(7.5), json!(7.25))));
        assert_eq!(first_difference(&a, &a), None);
        assert_eq!(first_difference(&json!([1, 2]), &json!([1, 2, 3])), Some((".length".into(), json!(2), json!(3))));
    }
}
