//! Run-time parameters: the ROS parameter services' validator and set action. A change
//! is validated once, here, against the whole tree ([`Params::with`]); the physics
//! thread receives the new, valid tree typed ([`ParamChange`]) and applies it between
//! two increments without parsing anything again.

use std::sync::{mpsc, Mutex};

use knee_core::friction::Friction;
use knee_io::Params;
use ros2_client::ParameterValue;

use crate::ros_types::parameter_to_yaml;

/// Parameters the node lets change while it runs. Every other parameter is refused with
/// a reason.
pub fn runtime_settable(name: &str) -> bool {
    name.starts_with("friction.")
        || matches!(
            name,
            "publish_rate" | "pressure_rate" | "input_timeout" | "overrun_policy"
        )
}

/// An applied change: the parameter's name and the whole tree after it, validated.
#[derive(Debug, Clone)]
pub struct ParamChange {
    /// The dotted name that changed (`friction.mu_c`).
    pub name: String,
    /// Its new value, as text for the log.
    pub value: String,
    /// The whole tree with the change.
    pub params: Params,
}

impl ParamChange {
    /// Whether the physics must act on it (a friction change).
    pub fn is_friction(&self) -> bool {
        self.name.starts_with("friction.")
    }
}

/// The node's current parameters and where applied changes go.
pub(crate) struct LiveParams {
    current: Mutex<Params>,
    tx: Mutex<mpsc::Sender<ParamChange>>,
}

impl LiveParams {
    /// Start from `params`; changes are sent to `tx`.
    pub fn new(params: Params, tx: mpsc::Sender<ParamChange>) -> LiveParams {
        LiveParams {
            current: Mutex::new(params),
            tx: Mutex::new(tx),
        }
    }

    /// The parameter services' validator: `Err` with the reason the change is refused.
    pub fn validate(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        let cur = self
            .current
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone();
        check(&cur, name, value).map(|_| ())
    }

    /// The parameter services' set action: apply the change and send it to the physics
    /// thread.
    pub fn apply(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        self.apply_all(&[(name.to_string(), value.clone())])
    }

    /// The current tree.
    pub fn current(&self) -> Params {
        self.current
            .lock()
            .unwrap_or_else(|e| e.into_inner())
            .clone()
    }

    /// Apply several changes all or nothing (each checked on the tree with the ones
    /// before it); the changed ones go to the physics thread, each with the final tree.
    pub fn apply_all(&self, changes: &[(String, ParameterValue)]) -> Result<(), String> {
        let mut cur = self.current.lock().unwrap_or_else(|e| e.into_inner());
        let mut tree = cur.clone();
        let mut changed = Vec::new();
        for (name, value) in changes {
            if let Some(new) = check(&tree, name, value)? {
                tree = new;
                changed.push((name, value));
            }
        }
        if changed.is_empty() {
            return Ok(());
        }
        *cur = tree.clone();
        let tx = self.tx.lock().unwrap_or_else(|e| e.into_inner());
        for (name, value) in changed {
            let text = serde_yaml_ng::to_string(&parameter_to_yaml(value))
                .unwrap_or_default()
                .trim()
                .to_string();
            let _ = tx.send(ParamChange {
                name: name.to_string(),
                value: text,
                params: tree.clone(),
            });
        }
        Ok(())
    }
}

/// The tree after setting `name` to `value` (`None`: no change), or why not.
fn check(cur: &Params, name: &str, value: &ParameterValue) -> Result<Option<Params>, String> {
    let new = cur
        .with(name, parameter_to_yaml(value))
        .map_err(|e| e.to_string())?;
    if new == *cur {
        return Ok(None);
    }
    if !runtime_settable(name) {
        return Err(format!(
            "`{name}` cannot change while the node runs (run-time settable: friction.*, \
             publish_rate, pressure_rate, input_timeout, overrun_policy); restart with \
             -p {name}:=VALUE"
        ));
    }
    if name.starts_with("friction.") {
        Friction::from_params(&new.sim.friction).map_err(|e| e.to_string())?;
    }
    Ok(Some(new))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn changes_are_validated_once_and_sent_whole() {
        let (tx, rx) = mpsc::channel();
        let live = LiveParams::new(Params::default(), tx);
        // out of range: refused with the key, nothing sent
        let e = live
            .apply("friction.mu_c", &ParameterValue::Double(-1.0))
            .unwrap_err();
        assert!(e.contains("friction.mu_c"), "{e}");
        // not settable while running
        let e = live
            .validate("contact.mesh_size", &ParameterValue::Double(0.0006))
            .unwrap_err();
        assert!(e.contains("cannot change while the node runs"), "{e}");
        assert!(rx.try_recv().is_err());
        // a friction change arrives as the whole valid tree
        live.apply("friction.mu_c", &ParameterValue::Double(0.2))
            .unwrap();
        let c = rx.try_recv().unwrap();
        assert!(c.is_friction());
        assert_eq!(c.params.sim.friction.mu_c, 0.2);
        // setting the same value again sends nothing
        live.apply("friction.mu_c", &ParameterValue::Double(0.2))
            .unwrap();
        assert!(rx.try_recv().is_err());
        // a dynamic law (bristle states per node) is taken at run time too
        live.apply("friction.model", &ParameterValue::String("lugre".into()))
            .unwrap();
        let c = rx.try_recv().unwrap();
        assert_eq!(c.params.sim.friction.model.to_string(), "lugre");
        // a value its law refuses is refused before it reaches the physics
        let e = live
            .apply("friction.mu_c", &ParameterValue::Double(-1.0))
            .unwrap_err();
        assert!(e.contains("mu_c"), "{e}");
        assert!(rx.try_recv().is_err());
        // all or nothing: a refused second change leaves the first unapplied
        let e = live
            .apply_all(&[
                ("friction.mu_c".into(), ParameterValue::Double(0.3)),
                ("contact.mesh_size".into(), ParameterValue::Double(0.0006)),
            ])
            .unwrap_err();
        assert!(e.contains("contact.mesh_size"), "{e}");
        assert_eq!(live.current().sim.friction.mu_c, 0.2);
        assert!(rx.try_recv().is_err());
        live.apply_all(&[
            ("friction.mu_c".into(), ParameterValue::Double(0.3)),
            ("publish_rate".into(), ParameterValue::Double(100.0)),
        ])
        .unwrap();
        let (a, b) = (rx.try_recv().unwrap(), rx.try_recv().unwrap());
        assert_eq!(
            (a.name.as_str(), b.name.as_str()),
            ("friction.mu_c", "publish_rate")
        );
        assert_eq!(a.params.publish_rate, 100.0);
        // a value that equals the current one is accepted even if not settable
        assert!(live
            .validate("contact.mesh_size", &ParameterValue::Double(0.0004))
            .is_ok());
    }
}
