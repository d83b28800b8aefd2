//! Schema migrations, applied on load to the JSON value before typed parsing.
//!
//! Each step takes the document of version n and returns one of version n + 1, adding a
//! [`Warning`] for anything the user should check. Versions:
//!
//! * **0** — the prototype layout (softpid before sessions had steps): a flat object with
//!   `finger_file`, `finger` (the definition), `design`, `dataset`, `model`, `gains`
//!   (`[kp, ki, kd]` or null), `extra_integrator` and `notes`.
//! * **1** — one section per step (finger, experiment, identification, controller,
//!   simulation).
//! * **2** — adds `verification` (the candidate table on the plant and which controller was
//!   adopted), between `controller` and `simulation`.
//! * **3** — the current layout of [`super::Session`]: the finger has an input range
//!   (`finger.definition.actuation.u_min/u_max`) and says where it comes from
//!   (`finger.range_source`, docs/architecture.md §3.12).
//!
//! v0 → v1 moves each field into its step; the v0 gains become manual gains
//! ([`super::TuningMethod::Manual`]) since v0 did not record how they were obtained; the
//! finger simulation settings (absent in v0) are the defaults. v1 → v2 inserts an empty
//! `verification` section: the controller of a v1 file was never verified on the plant, and
//! a [`Warning`] says so (run the verification step to get the candidate table). v2 → v3 gives
//! a finger without an input range the default finger's (0–40), records it as migrated, and
//! warns: the stored controller and candidate table were made without it (run Tune and Verify
//! again to get a controller limited to it).

use serde_json::{Map, Value, json};

use super::{ControllerSettings, IdentSettings, SCHEMA_VERSION, SessionError, Warning};
use crate::control::Gains;
use crate::plant::SimSettings;

/// Migrate `doc` from schema `from` to [`SCHEMA_VERSION`].
pub fn migrate(
    mut doc: Value,
    from: u64,
    file: &str,
    warnings: &mut Vec<Warning>,
) -> Result<Value, SessionError> {
    let mut v = from;
    while v < u64::from(SCHEMA_VERSION) {
        doc = match v {
            0 => v0_to_v1(doc, file, warnings)?,
            1 => v1_to_v2(doc, file, warnings)?,
            2 => v2_to_v3(doc, warnings),
            _ => {
                return Err(SessionError::Field {
                    file: file.into(),
                    path: "schema_version".into(),
                    msg: format!("no migration from version {v}"),
                });
            }
        };
        v += 1;
    }
    warnings.push(Warning {
        path: "schema_version".into(),
        message: format!(
            "migrated from schema version {from} to {SCHEMA_VERSION}; saving writes version {SCHEMA_VERSION}"
        ),
    });
    Ok(doc)
}

fn to_value<T: serde::Serialize>(t: &T, file: &str) -> Result<Value, SessionError> {
    serde_json::to_value(t).map_err(|e| SessionError::Serialise {
        file: file.into(),
        msg: e.to_string(),
    })
}

fn v2_to_v3(mut doc: Value, warnings: &mut Vec<Warning>) -> Value {
    if let Some(o) = doc.as_object_mut() {
        o.insert("schema_version".into(), json!(3));
    }
    let default = crate::plant::FingerDef::default_finger().input_range();
    let act = doc
        .get_mut("finger")
        .and_then(|f| f.get_mut("definition"))
        .and_then(|d| d.get_mut("actuation"))
        .and_then(Value::as_object_mut);
    if let (Some(act), Some((lo, hi))) = (act, default)
        && !(act.contains_key("u_min") && act.contains_key("u_max"))
    {
        act.insert("u_min".into(), json!(lo));
        act.insert("u_max".into(), json!(hi));
        if let Some(f) = doc.get_mut("finger").and_then(Value::as_object_mut) {
            f.insert("range_source".into(), json!({"kind": "migrated"}));
        }
        warnings.push(Warning {
            path: "finger.definition.actuation".into(),
            message: format!(
                "this session predates input ranges: the finger gets the default finger's range {lo}–{hi}; its controller and candidate table were made without it, so run Tune and Verify again for a controller limited to it"
            ),
        });
    }
    doc
}

fn v1_to_v2(doc: Value, file: &str, warnings: &mut Vec<Warning>) -> Result<Value, SessionError> {
    let Value::Object(old) = doc else {
        return Err(SessionError::NotASession {
            file: file.into(),
            found: "not an object".into(),
        });
    };
    // Rebuild in declaration order, `verification` right after `controller`.
    let mut out = Map::new();
    let mut inserted = false;
    for (k, v) in old {
        let after_controller = k == "controller";
        if k == "simulation" && !inserted {
            out.insert(
                "verification".into(),
                json!({"result": null, "adopted": null}),
            );
            inserted = true;
        }
        out.insert(k, v);
        if after_controller && !inserted {
            out.insert(
                "verification".into(),
                json!({"result": null, "adopted": null}),
            );
            inserted = true;
        }
    }
    if !inserted {
        out.insert(
            "verification".into(),
            json!({"result": null, "adopted": null}),
        );
    }
    out.insert("schema_version".into(), json!(2));
    warnings.push(Warning {
        path: "verification".into(),
        message: "schema version 1 had no plant verification: the controller is not verified on the plant; run the verification step".into(),
    });
    Ok(Value::Object(out))
}

fn v0_to_v1(doc: Value, file: &str, warnings: &mut Vec<Warning>) -> Result<Value, SessionError> {
    let mut old: Map<String, Value> = match doc {
        Value::Object(m) => m,
        _ => {
            return Err(SessionError::NotASession {
                file: file.into(),
                found: "not an object".into(),
            });
        }
    };
    let mut take = |k: &str| old.remove(k);
    let format = take("format").unwrap_or(Value::Null);
    take("schema_version");
    let required = |v: Option<Value>, path: &str| {
        v.ok_or_else(|| SessionError::Field {
            file: file.into(),
            path: path.into(),
            msg: "required field is missing (schema version 0)".into(),
        })
    };
    let finger = required(take("finger"), "finger")?;
    let design = required(take("design"), "design")?;
    let name = take("name").unwrap_or_else(|| json!("migrated"));
    let notes = take("notes").unwrap_or_else(|| json!(""));
    let version = take("softpid_version").unwrap_or_else(|| json!("unknown (schema 0)"));
    let finger_file = take("finger_file").unwrap_or(Value::Null);
    let dataset = take("dataset").unwrap_or(Value::Null);
    let model = take("model").unwrap_or(Value::Null);
    let extra = take("extra_integrator");
    let gains = take("gains");

    let mut ctrl = ControllerSettings::default();
    if let Some(e) = &extra {
        ctrl.extra_integrator = e.as_bool().ok_or_else(|| SessionError::Field {
            file: file.into(),
            path: "extra_integrator".into(),
            msg: format!("expected true or false, found {}", super::store::short(e)),
        })?;
        if !ctrl.extra_integrator {
            ctrl.derivative = crate::control::Derivative::Backward;
        }
    }
    match gains {
        None | Some(Value::Null) => {}
        Some(g) => {
            let arr: Option<Vec<f64>> = g
                .as_array()
                .filter(|a| a.len() == 3)
                .and_then(|a| a.iter().map(Value::as_f64).collect());
            let [kp, ki, kd] = arr
                .and_then(|a| <[f64; 3]>::try_from(a).ok())
                .ok_or_else(|| SessionError::Field {
                    file: file.into(),
                    path: "gains".into(),
                    msg: format!("expected [kp, ki, kd], found {}", super::store::short(&g)),
                })?;
            ctrl.method = super::TuningMethod::Manual {
                gains: Gains { kp, ki, kd },
            };
            warnings.push(Warning {
                path: "controller.settings.method".into(),
                message: "the schema-0 gains are kept as manual gains; tune again to get the loop analysis".into(),
            });
        }
    }
    let mut out = Map::new();
    out.insert("format".into(), format);
    out.insert("schema_version".into(), json!(1));
    out.insert("softpid_version".into(), version);
    out.insert("name".into(), name);
    out.insert("notes".into(), notes);
    out.insert(
        "timestamps".into(),
        json!({"created": null, "modified": null}),
    );
    out.insert(
        "finger".into(),
        json!({"source": finger_file, "definition": finger, "sim": to_value(&SimSettings::default(), file)?}),
    );
    out.insert(
        "experiment".into(),
        json!({"source": {"kind": "generated"}, "design": design, "dataset": dataset}),
    );
    out.insert(
        "identification".into(),
        json!({"settings": to_value(&IdentSettings::default(), file)?, "model": model}),
    );
    out.insert(
        "controller".into(),
        json!({"settings": to_value(&ctrl, file)?, "result": null}),
    );
    // Keys v0 did not define: keep them at the top level, where the typed parse reports
    // them as unknown fields.
    for (k, v) in old {
        out.insert(k, v);
    }
    Ok(Value::Object(out))
}
