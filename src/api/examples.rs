//! Examples and common headers for the OpenAPI document, added after
//! utoipa has generated it: response bodies recorded from a real server
//! (`examples.json`, with long arrays cut short), the headers every
//! response carries (`x-request-id`) and examples of `Location` and
//! `Retry-After`.

use serde_json::{json, Map, Value};
use utoipa::openapi::OpenApi;

/// Recorded bodies: `responses["METHOD /path STATUS"]` for one operation
/// (its JSON body, or the body of its only media type),
/// `responses["METHOD /path STATUS MEDIA/TYPE"]` for one media type of an
/// operation that has several (`GET /v1/jobs/{id}/path`'s files), and
/// `problems["STATUS"]` for every problem+json response of that status
/// that has none of its own.
const EXAMPLES: &str = include_str!("examples.json");

/// The document as JSON with examples and common headers in place (JSON
/// because utoipa's types do not read back every document they write).
pub fn document(doc: OpenApi) -> Value {
    let mut value = serde_json::to_value(&doc).unwrap_or(Value::Null);
    let examples: Value = serde_json::from_str(EXAMPLES).unwrap_or(Value::Null);
    add(&mut value, &examples);
    value
}

fn add(doc: &mut Value, examples: &Value) {
    let Some(paths) = doc.get_mut("paths").and_then(Value::as_object_mut) else {
        return;
    };
    for (path, item) in paths.iter_mut() {
        let Some(item) = item.as_object_mut() else {
            continue;
        };
        for (method, operation) in item.iter_mut() {
            let Some(responses) = operation
                .get_mut("responses")
                .and_then(Value::as_object_mut)
            else {
                continue;
            };
            for (status, response) in responses.iter_mut() {
                let key = format!("{} {path} {status}", method.to_uppercase());
                let recorded = |key: &str| examples.pointer(&format!("/responses/{}", escape(key)));
                let generic = examples.pointer(&format!("/problems/{status}"));
                document_response(response, path, &key, &recorded, generic);
            }
        }
    }
}

/// JSON Pointer escaping of one reference token (RFC 6901).
fn escape(token: &str) -> String {
    token.replace('~', "~0").replace('/', "~1")
}

fn document_response<'a>(
    response: &mut Value,
    path: &str,
    key: &str,
    recorded: &dyn Fn(&str) -> Option<&'a Value>,
    generic: Option<&'a Value>,
) {
    let own = recorded(key);
    let Some(response) = response.as_object_mut() else {
        return;
    };
    let headers = response
        .entry("headers")
        .or_insert_with(|| Value::Object(Map::new()));
    if let Some(headers) = headers.as_object_mut() {
        headers.insert(
            "x-request-id".into(),
            json!({
                "description": "The request's id: the client's own `x-request-id`, or a new UUID. The logs repeat it.",
                "schema": {"type": "string"},
                "example": "3f2b8c1e-6d7a-4b8e-9c0d-1a2b3c4d5e6f"
            }),
        );
        if let Some(location) = headers.get_mut("Location").and_then(Value::as_object_mut) {
            location.insert("example".into(), json!(location_example(path)));
        }
        if let Some(retry) = headers
            .get_mut("Retry-After")
            .and_then(Value::as_object_mut)
        {
            retry.insert("example".into(), json!(5));
        }
    }
    let Some(content) = response.get_mut("content").and_then(Value::as_object_mut) else {
        return;
    };
    let only = content.len() == 1;
    for (media_type, body) in content.iter_mut() {
        let Some(body) = body.as_object_mut() else {
            continue;
        };
        if body.contains_key("example") || body.contains_key("examples") {
            continue;
        }
        // The operation's recorded body is its JSON or its only body: a
        // JSON document is no example of a file in another format.
        let example = match media_type.as_str() {
            "application/problem+json" => own.or(generic),
            "application/json" => own,
            other => recorded(&format!("{key} {other}")).or(own.filter(|_| only)),
        };
        if let Some(example) = example {
            body.insert("example".into(), example.clone());
        }
    }
}

/// Where a created resource of `path`'s collection lives.
fn location_example(path: &str) -> String {
    match path {
        "/v1/jobs" => "/v1/jobs/job-0193d5e2-4b7a-7c1e-9f3a-2d6b8e0c4a51".into(),
        "/v1/studies" => "/v1/studies/study-0193d5e2-6a10-7b2c-8e4f-5c7d9a1b3e62".into(),
        "/v1/terrains" => "/v1/terrains/terrain-0193d5e1-f2c4-7e58-a61b-9d3c7b5e2f04".into(),
        other => other.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_response_gets_a_request_id_header_and_bodies_get_examples() {
        let doc = crate::api::openapi();
        let mut responses = 0;
        for (path, item) in doc["paths"].as_object().expect("paths") {
            for (method, operation) in item.as_object().expect("item") {
                for (status, response) in operation["responses"].as_object().expect("responses") {
                    responses += 1;
                    let at = format!("{method} {path} {status}");
                    assert!(response["headers"].get("x-request-id").is_some(), "{at}");
                    for (media, body) in response["content"].as_object().into_iter().flatten() {
                        assert!(body.get("example").is_some(), "{at} {media} has no example");
                    }
                    if let Some(location) = response["headers"].get("Location") {
                        assert!(location["example"].is_string(), "{at}");
                    }
                }
            }
        }
        assert!(responses > 40, "only {responses} responses");
    }

    /// Every `$ref` in `value`, with where it was found.
    fn refs<'a>(value: &'a Value, at: String, out: &mut Vec<(String, &'a str)>) {
        match value {
            Value::Object(map) => {
                for (k, v) in map {
                    match (k.as_str(), v) {
                        ("$ref", Value::String(target)) => out.push((at.clone(), target)),
                        _ => refs(v, format!("{at}/{k}"), out),
                    }
                }
            }
            Value::Array(items) => {
                for (i, v) in items.iter().enumerate() {
                    refs(v, format!("{at}/{i}"), out);
                }
            }
            _ => {}
        }
    }

    #[test]
    fn every_reference_resolves_inside_the_document() {
        let doc = crate::api::openapi();
        let mut found = Vec::new();
        refs(&doc, String::new(), &mut found);
        assert!(found.len() > 50, "only {} references", found.len());
        for (at, target) in found {
            let pointer = target
                .strip_prefix('#')
                .unwrap_or_else(|| panic!("{at}: external reference {target}"));
            assert!(
                doc.pointer(pointer).is_some(),
                "{at}: {target} is not in the document"
            );
        }
    }

    #[test]
    fn every_link_names_an_operation_with_its_parameters() {
        let doc = crate::api::openapi();
        let mut operations = std::collections::HashMap::new();
        for item in doc["paths"].as_object().expect("paths").values() {
            for operation in item.as_object().expect("item").values() {
                if let Some(id) = operation["operationId"].as_str() {
                    operations.insert(id.to_string(), operation);
                }
            }
        }
        let mut links = 0;
        for (path, item) in doc["paths"].as_object().expect("paths") {
            for operation in item.as_object().expect("item").values() {
                for response in operation["responses"].as_object().into_iter().flatten() {
                    for (name, link) in response.1["links"].as_object().into_iter().flatten() {
                        links += 1;
                        let target = link["operationId"].as_str().expect("operationId");
                        let Some(op) = operations.get(target) else {
                            panic!("{path} link {name}: no operation {target}");
                        };
                        for param in link["parameters"].as_object().expect("parameters").keys() {
                            let declared = op["parameters"]
                                .as_array()
                                .into_iter()
                                .flatten()
                                .any(|p| p["name"] == param.as_str());
                            assert!(declared, "{path} link {name}: {target} has no {param}");
                        }
                    }
                }
            }
        }
        assert!(links >= 14, "only {links} links");
    }

    /// A query string can always be malformed (a repeated or undecodable
    /// field), so an operation reading one must document its 400.
    #[test]
    fn operations_with_a_query_document_a_400() {
        let doc = crate::api::openapi();
        let mut checked = 0;
        for (path, item) in doc["paths"].as_object().expect("paths") {
            for (method, operation) in item.as_object().expect("item") {
                let has_query = operation["parameters"]
                    .as_array()
                    .into_iter()
                    .flatten()
                    .any(|p| p["in"] == "query");
                if has_query {
                    checked += 1;
                    assert!(
                        operation["responses"].get("400").is_some(),
                        "{method} {path} reads a query but documents no 400"
                    );
                }
            }
        }
        assert!(checked >= 5, "only {checked} operations with a query");
    }

    /// The recorded bodies came from a real server: each must validate
    /// against the schema its response documents, or the schema is wrong.
    #[test]
    fn every_json_example_validates_against_its_schema() {
        let doc = crate::api::openapi();
        let components = doc["components"].clone();
        let mut checked = 0;
        for (path, item) in doc["paths"].as_object().expect("paths") {
            for (method, operation) in item.as_object().expect("item") {
                for (status, response) in operation["responses"].as_object().expect("responses") {
                    for (media, body) in response["content"].as_object().into_iter().flatten() {
                        if !matches!(
                            media.as_str(),
                            "application/json"
                                | "application/problem+json"
                                | "application/geo+json"
                        ) {
                            continue;
                        }
                        let (Some(schema), Some(example)) =
                            (body.get("schema"), body.get("example"))
                        else {
                            continue;
                        };
                        let mut root = schema.clone();
                        root["components"] = components.clone();
                        let validator = jsonschema::validator_for(&root)
                            .unwrap_or_else(|e| panic!("{method} {path} {status}: {e}"));
                        let errors: Vec<String> = validator
                            .iter_errors(example)
                            .map(|e| format!("{e} (at {})", e.instance_path()))
                            .collect();
                        assert!(
                            errors.is_empty(),
                            "{method} {path} {status} {media}: {errors:#?}"
                        );
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 40, "only {checked} examples checked");

        // The check has teeth: references resolve, so a wrong value fails.
        let mut root = json!({"$ref": "#/components/schemas/AlgorithmSpec"});
        root["components"] = components;
        let validator = jsonschema::validator_for(&root).expect("schema");
        assert!(validator.is_valid(&json!({"name": "nqsma", "alpha": 0.6})));
        assert!(!validator.is_valid(&json!({"name": "gwo", "alpha": 0.7})));
        assert!(!validator.is_valid(&json!({"name": "nope"})));
    }

    #[test]
    fn recorded_examples_name_real_operations() {
        let examples: Value = serde_json::from_str(EXAMPLES).expect("examples.json");
        let doc = crate::api::openapi();
        for key in examples["responses"].as_object().expect("responses").keys() {
            let mut parts = key.splitn(4, ' ');
            let (method, path, status) = (parts.next(), parts.next(), parts.next());
            let (Some(method), Some(path), Some(status)) = (method, path, status) else {
                panic!("bad key {key}");
            };
            let response = &doc["paths"][path][method.to_lowercase()]["responses"][status];
            assert!(response.is_object(), "{key} is not an operation's response");
            if let Some(media_type) = parts.next() {
                assert!(
                    response["content"].get(media_type).is_some(),
                    "{key}: the response has no {media_type} body"
                );
            }
        }
    }
}
