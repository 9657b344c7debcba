//! JSON Schemas and log levels of the record channels, chosen by the topic's shape.

use crate::record::Level;

/// The log level a channel's records are written at: transitions only in `full`, episodes and
/// simulations from `episodes` up, everything else (policies, J tables, nodes, tallies, digests)
/// at every level.
pub fn level_for(topic: &str) -> Level {
    match topic.rsplit('/').next().unwrap_or_default() {
        "transition" => Level::Full,
        "episode" | "simulation" => Level::Episodes,
        _ => Level::Summary,
    }
}

/// (schema name, JSON Schema text) for a topic.
pub fn schema_for(topic: &str) -> (&'static str, &'static str) {
    let last = topic.rsplit('/').next().unwrap_or_default();
    match (topic.split('/').nth(1).unwrap_or_default(), last) {
        (_, "episode") => ("tenon.Episode", EPISODE),
        (_, "transition") => ("tenon.Transition", TRANSITION),
        (_, "simulation") => ("tenon.Simulation", SIMULATION),
        (_, "node") => ("tenon.Node", NODE),
        ("eval", "summary") => ("tenon.Tally", TALLY),
        ("policy", _) => ("tenon.Policy", POLICY),
        ("jtable", _) => ("tenon.JTableRow", JTABLE_ROW),
        ("digest", _) => ("tenon.Digest", DIGEST),
        ("run", _) => ("tenon.RunSummary", RUN_SUMMARY),
        _ => ("tenon.Any", ANY),
    }
}

const EPISODE: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"tenon.Episode","type":"object",
"properties":{"episode":{"type":"integer"},"theta":{"type":"number"},"steps":{"type":"integer"},"cost":{"type":"number"},
"outcome":{"type":"string","enum":["goal","outside","over"]},"switched_to":{"type":"string"},"switch_step":{"type":"integer"}},
"required":["episode","theta","steps","cost","outcome"]}"#;

const TRANSITION: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"tenon.Transition","type":"object",
"properties":{"episode":{"type":"integer"},"t":{"type":"integer"},"theta":{"type":"number"},"s":{"type":"integer"},
"action":{"type":"integer"},"next":{"type":"integer"},"cost":{"type":"number"},"state":{}},
"required":["episode","t","theta","s","action","next","cost","state"]}"#;

const SIMULATION: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"tenon.Simulation","type":"object",
"properties":{"simulation":{"type":"integer"},"theta":{"type":"number"},"cell":{"type":"integer"},
"path":{"type":"array","items":{"type":"array","items":{"type":"integer"},"minItems":2,"maxItems":2}},
"leaf_value":{"type":"number"},"total":{"type":"number"}},"required":["simulation","theta","cell","path","leaf_value","total"]}"#;

const NODE: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"tenon.Node","type":"object",
"properties":{"id":{"type":"integer"},"parent":{"type":"integer"},"action":{"type":"integer"},"outcome":{"type":"integer"},
"depth":{"type":"integer"},"arrivals":{"type":"array","items":{"type":"integer"}},
"edges":{"type":"array","items":{"type":"object","properties":{"action":{"type":"integer"},"n":{"type":"integer"},
"q":{"type":"number"},"theta_total":{"type":"array","items":{"type":"integer"}}},"required":["action","n","q","theta_total"]}}},
"required":["id","parent","action","outcome","depth","arrivals","edges"]}"#;

const TALLY: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"tenon.Tally","type":"object",
"properties":{"episodes":{"type":"integer"},"success":{"type":"integer"},"outside":{"type":"integer"},"over":{"type":"integer"},
"mean_steps_success":{"type":"number"},"mean_cost":{"type":"number"},"cost_se":{"type":"number"},"bins":{"type":"array"}},
"required":["episodes","success","outside","over","mean_steps_success","mean_cost","cost_se","bins"]}"#;

const POLICY: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"tenon.Policy","type":"object",
"properties":{"name":{"type":"string"},"source":{},"actions":{"type":"array","items":{"type":"integer"}}},"required":["name","source","actions"]}"#;

const JTABLE_ROW: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"tenon.JTableRow","type":"object",
"properties":{"cell":{"type":"integer"},"low":{"type":"number"},"high":{"type":"number"},
"value":{"type":"array","items":{"type":"number"}},"visits":{"type":"array","items":{"type":"integer"}}},
"required":["cell","low","high","value","visits"]}"#;

const DIGEST: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"tenon.Digest","type":"object",
"properties":{"stage":{"type":"string"},"blake3":{"type":"string","pattern":"^[0-9a-f]{64}$"}},"required":["stage","blake3"]}"#;

const RUN_SUMMARY: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"tenon.RunSummary","type":"object",
"properties":{"message_counts":{"type":"object","additionalProperties":{"type":"integer"}}},"required":["message_counts"]}"#;

const ANY: &str = r#"{"$schema":"https://json-schema.org/draft/2020-12/schema","title":"tenon.Any"}"#;
