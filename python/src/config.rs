//! The learners by name, their configuration from Python keywords, and what the package stores
//! in a state's metadata so that the `gfi` tool reads it.

use gfi_core::{
    ActionBounds, GfiConfig, GoalChoice, LearnerConfig, Method, MooreConfig, Region, RfiConfig,
};
use serde_json::{Map, Value};

/// The learners `gfi.Learner(method=...)` accepts: the `gfi` tool's names and ours for a range
/// not known in advance.
pub(crate) const METHODS: [&str; 6] =
    ["gfi", "gfi-paper", "gfi-paper-are", "gfi-open-range", "moore", "rfi"];

/// Fields of `gfi_core::LearnerConfig` a keyword may set (the others are arguments of their
/// own: `region`, `method`, `seed`). Every other keyword goes to the method's configuration.
const LEARNER_FIELDS: [&str; 4] = ["goal", "goodness_k", "penalty", "stream_index"];

/// The configuration of learner `method` over `region` for actions in `bounds`, with the
/// defaults the `gfi` tool uses for the same name (`gfi plant`'s: frontier steps of 5 % of the
/// region's width for `gfi-paper-are`), and for `gfi-open-range` ours for an open range
/// ([`GfiConfig::open_range`] with the open frontier of the flexible-PUMA experiment: steps of
/// 5 % of the reach, at least 0.5 % of the region's width along axis 0, three goals in four on
/// the frontier).
pub(crate) fn base_config(
    method: &str,
    region: Region,
    bounds: &ActionBounds,
    seed: u64,
) -> Result<LearnerConfig, String> {
    let learner = match method {
        "gfi" => Method::Gfi(GfiConfig::default()),
        "gfi-paper" | "gfi-paper-are" => Method::Gfi(GfiConfig::paper()),
        "gfi-open-range" => Method::Gfi(GfiConfig::open_range()),
        "moore" => Method::Moore(MooreConfig::default()),
        "rfi" => Method::Rfi(RfiConfig::from_bounds(bounds)),
        other => {
            return Err(format!("unknown method {other:?}: expected one of {METHODS:?}"));
        }
    };
    let width = match (region.lower.first(), region.upper.first()) {
        (Some(lo), Some(hi)) => hi - lo,
        _ => 0.0,
    };
    let mut config = LearnerConfig::new(learner, region, seed);
    match method {
        "gfi-paper-are" => config.goal = GoalChoice::Frontier { axis: 0, step_fraction: 0.05 },
        "gfi-open-range" => {
            config.goal = GoalChoice::OpenFrontier {
                axis: 0,
                step_fraction: 0.05,
                min_step: 0.005 * width,
                frontier_share: 0.75,
            };
        }
        _ => {}
    }
    Ok(config)
}

/// Merges `patch` into `base`: objects key by key (recursively), anything else replaced.
fn merge(base: &mut Value, patch: Value) {
    match (base, patch) {
        (Value::Object(b), Value::Object(p)) => {
            for (k, v) in p {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// `config` with the keyword overrides `overrides` (a JSON object): the fields of
/// [`LEARNER_FIELDS`] at the top, every other key in the method's own configuration, nested
/// objects merged field by field (`screen={"tol": 5}` changes the tolerance alone). Unknown
/// fields and values of the wrong type are refused, naming them.
pub(crate) fn with_overrides(
    config: LearnerConfig,
    method: &str,
    overrides: Value,
) -> Result<LearnerConfig, String> {
    let Value::Object(overrides) = overrides else {
        return Err("the configuration keywords must form a mapping".into());
    };
    if overrides.is_empty() {
        return Ok(config);
    }
    let mut value = serde_json::to_value(&config).map_err(|e| e.to_string())?;
    let (mut top, mut inner) = (Map::new(), Map::new());
    for (k, v) in overrides {
        if LEARNER_FIELDS.contains(&k.as_str()) {
            top.insert(k, v);
        } else {
            inner.insert(k, v);
        }
    }
    merge(&mut value, Value::Object(top));
    if !inner.is_empty() {
        // `Method` is externally tagged: {"Gfi": {...}}.
        let Some(Value::Object(tagged)) = value.get_mut("method") else {
            return Err("the method's configuration is not an object".into());
        };
        let Some(slot) = tagged.values_mut().next() else {
            return Err("the method's configuration is empty".into());
        };
        merge(slot, Value::Object(inner));
    }
    serde_json::from_value(value).map_err(|e| {
        format!(
            "method {method:?}: {e} (keywords {LEARNER_FIELDS:?} configure the learner, every \
             other one the method; see Learner.config for the names and defaults)"
        )
    })
}

/// The metadata of a state the package starts: what `gfi`'s `StateInfo` reads (command,
/// learner, task, hello), so that `gfi evaluate` and `gfi inspect` name the learner.
pub(crate) fn metadata(method: &str) -> String {
    let mut m = Map::new();
    m.insert("command".into(), Value::from("python"));
    m.insert("learner".into(), Value::from(method));
    m.insert("task".into(), Value::Null);
    m.insert("hello".into(), Value::Null);
    Value::Object(m).to_string()
}

/// The learner's name in a state: the one `gfi` (or this package) stored, else the method's
/// family, as `gfi evaluate` reports it.
pub(crate) fn method_of(metadata: Option<&str>, config: &LearnerConfig) -> String {
    let stored = metadata
        .and_then(|m| serde_json::from_str::<Value>(m).ok())
        .and_then(|v| v.get("learner").and_then(Value::as_str).map(str::to_owned));
    stored.unwrap_or_else(|| {
        match config.method {
            Method::Gfi(_) => "gfi",
            Method::Moore(_) => "moore",
            Method::Rfi(_) => "rfi",
        }
        .to_owned()
    })
}

/// The evaluation grid's counts per axis the `gfi` tool uses (`gfi evaluate`): 101 goals in
/// 1-d, 26 × 13 in 2-d, beyond about 20 000 goals.
pub(crate) fn grid_counts(n: usize) -> Vec<usize> {
    match n {
        1 => vec![101],
        2 => vec![26, 13],
        _ => {
            let per = (20_000f64.powf(1.0 / n as f64).floor() as usize).max(2);
            vec![per; n]
        }
    }
}
