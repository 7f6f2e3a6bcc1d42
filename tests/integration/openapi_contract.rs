//! The OpenAPI document as client generators read it (issue 13, item 2):
//! tagged unions carry a discriminator and named variants, every
//! operation states its security, each media type has an example of its
//! own format, and no schema uses the tuple form that stops
//! openapi-python-client. `.ci/contract` runs the generators themselves.

use ridgeline::optim::AlgorithmSpec;
use serde_json::{json, Value};

fn document() -> Value {
    ridgeline::api::openapi()
}

/// The component a `#/components/schemas/NAME` reference names.
fn component<'a>(doc: &'a Value, reference: &str) -> &'a Value {
    let name = reference
        .strip_prefix("#/components/schemas/")
        .unwrap_or_else(|| panic!("{reference} is not a component reference"));
    let schema = &doc["components"]["schemas"][name];
    assert!(schema.is_object(), "{reference} is not in the document");
    schema
}

/// Checks that the component `name` is a `oneOf` of references, one per
/// tag, under a discriminator on `tag_field` whose mapping is exact, and
/// that each variant is titled by its component name and accepts only its
/// tag. Returns the variants' names by tag.
fn tagged_union(doc: &Value, name: &str, tag_field: &str) -> Vec<(String, String)> {
    let schema = &doc["components"]["schemas"][name];
    assert_eq!(
        schema["discriminator"]["propertyName"], tag_field,
        "{name}: {schema:#}"
    );
    assert_eq!(schema["type"], "object", "{name}: a string is no {name}");
    let mapping = schema["discriminator"]["mapping"]
        .as_object()
        .unwrap_or_else(|| panic!("{name} has no discriminator mapping"));
    let refs: Vec<&str> = schema["oneOf"]
        .as_array()
        .unwrap_or_else(|| panic!("{name} is not a oneOf"))
        .iter()
        .map(|item| item["$ref"].as_str().expect("every variant is a reference"))
        .collect();
    assert_eq!(refs.len(), mapping.len(), "{name}: one mapping per variant");
    let mut variants = Vec::new();
    for (tag, reference) in mapping {
        let reference = reference.as_str().expect("a reference");
        assert!(
            refs.contains(&reference),
            "{name}: {reference} not in oneOf"
        );
        let variant = component(doc, reference);
        let title = variant["title"].as_str().expect("a title");
        assert_eq!(Some(title), reference.rsplit('/').next(), "{reference}");
        assert_eq!(variant["properties"][tag_field]["enum"], json!([tag]));
        assert!(
            variant["required"]
                .as_array()
                .is_some_and(|r| r.contains(&json!(tag_field))),
            "{reference} does not require {tag_field}"
        );
        variants.push((tag.clone(), title.to_string()));
    }
    variants
}

#[test]
fn openapi_tagged_unions_have_a_discriminator_and_named_variants() {
    let doc = document();
    let algorithms = tagged_union(&doc, "AlgorithmSpec", "name");
    let mut tags: Vec<&str> = algorithms.iter().map(|(tag, _)| tag.as_str()).collect();
    let mut names = AlgorithmSpec::NAMES.to_vec();
    tags.sort_unstable();
    names.sort_unstable();
    assert_eq!(tags, names);
    assert!(algorithms.contains(&("nqsma".into(), "NqsmaAlgorithm".into())));
    assert!(algorithms.contains(&("lshade".into(), "LshadeAlgorithm".into())));
    assert_eq!(
        tagged_union(&doc, "ObjectiveSpec", "profile"),
        [
            ("paper".to_string(), "PaperObjective".to_string()),
            ("spso".into(), "SpsoObjective".into())
        ]
    );
    assert_eq!(
        tagged_union(&doc, "Obstacle", "type"),
        [
            ("cylinder".to_string(), "CylinderObstacle".to_string()),
            ("sphere".into(), "SphereObstacle".into())
        ]
    );
    // A variant keeps its own fields and refuses others.
    let nqsma = component(&doc, "#/components/schemas/NqsmaAlgorithm");
    assert!(nqsma["properties"]["alpha"].is_object());
    assert_eq!(nqsma["additionalProperties"], false);
}

/// Every `oneOf` in `value` whose variants are all objects with one
/// single-valued string property in common (a serde tag), with its place.
fn tagged_one_ofs(value: &Value, at: String, out: &mut Vec<String>) {
    match value {
        Value::Object(map) => {
            if let Some(Value::Array(items)) = map.get("oneOf") {
                let tags = |item: &Value| -> Vec<String> {
                    let properties = item["properties"].as_object();
                    properties
                        .into_iter()
                        .flatten()
                        .filter(|(_, p)| p["enum"].as_array().is_some_and(|e| e.len() == 1))
                        .map(|(name, _)| name.clone())
                        .collect()
                };
                let first = items.first().map(tags).unwrap_or_default();
                let common = first
                    .iter()
                    .any(|tag| items.iter().all(|item| tags(item).contains(tag)));
                if items.len() > 1 && common {
                    out.push(at.clone());
                }
            }
            for (key, child) in map {
                tagged_one_ofs(child, format!("{at}/{key}"), out);
            }
        }
        Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                tagged_one_ofs(child, format!("{at}/{i}"), out);
            }
        }
        _ => {}
    }
}

#[test]
fn openapi_has_no_inline_tagged_union_left() {
    let doc = document();
    let mut inline = Vec::new();
    tagged_one_ofs(&doc, String::new(), &mut inline);
    assert!(
        inline.is_empty(),
        "tagged oneOf without named variants: {inline:?}"
    );
    // The search finds one when there is one.
    let mut found = Vec::new();
    let sample = json!({"oneOf": [
        {"properties": {"kind": {"enum": ["a"]}}},
        {"properties": {"kind": {"enum": ["b"]}, "x": {}}}
    ]});
    tagged_one_ofs(&sample, "#".into(), &mut found);
    assert_eq!(found, ["#"]);
}

/// Every `prefixItems` or `items: false` in `value`, with its place.
fn tuples(value: &Value, at: String, out: &mut Vec<String>) {
    match value {
        Value::Object(map) => {
            if map.contains_key("prefixItems") || map.get("items") == Some(&Value::Bool(false)) {
                out.push(at.clone());
            }
            for (key, child) in map {
                tuples(child, format!("{at}/{key}"), out);
            }
        }
        Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                tuples(child, format!("{at}/{i}"), out);
            }
        }
        _ => {}
    }
}

#[test]
fn openapi_states_pairs_as_two_item_arrays_not_tuples() {
    let doc = document();
    let mut found = Vec::new();
    tuples(&doc, String::new(), &mut found);
    assert!(found.is_empty(), "tuple schemas: {found:?}");
    let origin = &doc["components"]["schemas"]["TerrainInfo"]["properties"]["origin"];
    assert_eq!(origin["type"], "array");
    assert_eq!(origin["items"]["type"], "number");
    assert_eq!(
        (&origin["minItems"], &origin["maxItems"]),
        (&json!(2), &json!(2))
    );
}

#[test]
fn openapi_states_security_on_every_operation() {
    let doc = document();
    assert_eq!(doc["servers"][0]["url"], "/");
    let mut open = Vec::new();
    for (path, item) in doc["paths"].as_object().expect("paths") {
        for (method, operation) in item.as_object().expect("item") {
            let security = &operation["security"];
            let expected = if path.starts_with("/v1/") {
                json!([{"bearer": []}])
            } else if path == "/metrics" {
                // Open unless --metrics-require-key.
                json!([{}, {"bearer": []}])
            } else {
                open.push(format!("{method} {path}"));
                json!([])
            };
            assert_eq!(security, &expected, "{method} {path}");
        }
    }
    open.sort();
    assert_eq!(open, ["get /livez", "get /readyz", "get /ui"]);
}

#[test]
fn openapi_path_downloads_have_examples_of_their_own_format() {
    let doc = document();
    let content = &doc["paths"]["/v1/jobs/{id}/path"]["get"]["responses"]["200"]["content"];
    let example = |media: &str| {
        let example = &content[media]["example"];
        assert!(!example.is_null(), "{media} has no example");
        example.clone()
    };
    let json = example("application/json");
    assert!(
        json["path"].is_array() && json["cost"].is_number(),
        "{json}"
    );

    let geojson = example("application/geo+json");
    assert_eq!(content["application/geo+json"]["schema"]["type"], "object");
    assert_eq!(geojson["type"], "FeatureCollection", "{geojson}");
    let features = geojson["features"].as_array().expect("features");
    assert_eq!(features[0]["geometry"]["type"], "LineString");
    let lonlat = &features[0]["geometry"]["coordinates"][0];
    assert!(
        lonlat[0].as_f64().is_some_and(|lon| lon.abs() <= 180.0),
        "{lonlat}"
    );

    let kml = example("application/vnd.google-earth.kml+xml");
    let kml = kml.as_str().expect("KML is text");
    assert!(kml.starts_with("<?xml") && kml.contains("<kml"), "{kml}");
    assert!(kml.contains("<LineString>"), "{kml}");

    let csv = example("text/csv");
    let csv = csv.as_str().expect("CSV is text");
    let header: Vec<&str> = csv.lines().next().expect("a header").split(',').collect();
    assert!(
        header.contains(&"x_m") && header.contains(&"lon_deg"),
        "{header:?}"
    );
    let columns = header.len();
    assert!(csv.lines().count() > 2, "{csv}");
    for line in csv.lines() {
        assert_eq!(line.split(',').count(), columns, "{line}");
    }
}

#[test]
fn openapi_event_stream_example_is_text_of_events() {
    let doc = document();
    let body = &doc["paths"]["/v1/jobs/{id}/events"]["get"]["responses"]["200"]["content"]
        ["text/event-stream"];
    // The stream is text; each event in it parses to a JobEvent.
    let schema = component(&doc, body["schema"]["$ref"].as_str().expect("a reference"));
    assert_eq!(schema["oneOf"][0]["type"], "string", "{schema:#}");
    let event = component(&doc, schema["oneOf"][1]["$ref"].as_str().expect("JobEvent"));
    assert_eq!(
        event["required"],
        json!(["event", "id", "data"]),
        "{event:#}"
    );
    let stream = body["example"].as_str().expect("the example is text");
    let events: Vec<&str> = stream.split("\n\n").filter(|e| !e.is_empty()).collect();
    assert!(events.len() >= 3, "{stream}");
    let mut names = Vec::new();
    for event in events {
        let field = |name: &str| {
            event
                .lines()
                .find_map(|line| line.strip_prefix(&format!("{name}: ")))
                .unwrap_or_else(|| panic!("no {name}: in {event}"))
        };
        let data: Value = serde_json::from_str(field("data")).expect("data is JSON");
        let name = field("event");
        match name {
            "status" => {
                assert!(data["status"].is_string(), "{data}");
                assert!(field("id").ends_with(data["status"].as_str().unwrap_or("")));
            }
            "progress" => assert!(data["iteration"].is_number(), "{data}"),
            other => panic!("unknown event {other}"),
        }
        names.push(name);
    }
    assert!(names.contains(&"progress"), "{names:?}");
    assert_eq!(names.last(), Some(&"status"));
}
