//! Reading server-sent event streams in tests.

use serde_json::Value;

/// `(event, id, data)` of each event of a server-sent event stream.
pub fn events(text: &str) -> Vec<(String, Option<String>, Value)> {
    text.split("\n\n")
        .filter_map(|block| {
            let (mut event, mut id, mut data) = (None, None, String::new());
            for line in block.lines() {
                if let Some(e) = line.strip_prefix("event:") {
                    event = Some(e.trim().to_string());
                } else if let Some(i) = line.strip_prefix("id:") {
                    id = Some(i.trim().to_string());
                } else if let Some(d) = line.strip_prefix("data:") {
                    data.push_str(d.trim_start());
                }
            }
            Some((event?, id, serde_json::from_str(&data).ok()?))
        })
        .collect()
}

/// `(event, id, data)` triples of the events of a stream that have an id.
pub fn with_ids(text: &str) -> Vec<(String, String, Value)> {
    events(text)
        .into_iter()
        .filter_map(|(event, id, data)| Some((event, id?, data)))
        .collect()
}
