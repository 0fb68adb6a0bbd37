//! ROS 2 parameter files and `-p NAME:=VALUE` overrides.
//!
//! A ROS 2 params file is YAML whose top level names nodes:
//!
//! ```yaml
//! knee_sim:                # the node name, "/knee_sim", "/ns/knee_sim" or "/**"
//!   ros__parameters:
//!     publish_rate: 200.0
//!     friction:            # nested maps …
//!       model: B2
//!     contact.mesh_size: 0.0004   # … and dotted keys mean the same
//! ```
//!
//! Values are YAML scalars or lists, as `ros2 param` writes them; an override value is
//! parsed the same way (`-p friction.mu_c:=0.1`, `-p friction.model:=A2`). Later sources
//! win: files in order, then overrides in order.
//!
//! Checks, in order, each with one message that names the key:
//! 1. the key exists (else: the nearest valid names);
//! 2. the value has the parameter's type (integers are accepted for doubles, as rclpy does
//!    not but users expect);
//! 3. the value is allowed (enum names list the allowed ones; ranges come from
//!    [`super::Section::validate`]).

use std::collections::BTreeMap;
use std::path::Path;

use serde_yaml_ng::{Mapping, Value};

use super::{Params, SimParams};
use crate::error::{Error, Result};

/// The node name the params files are searched for by default.
pub const NODE_NAME: &str = "knee_sim";

/// One user-supplied value with where it came from (file path or `-p`).
pub type Entry = (String, Value, String);

/// Flatten nested mappings into dotted keys. Lists and scalars are leaves.
pub fn flatten_value(v: &Value) -> BTreeMap<String, Value> {
    let mut out = BTreeMap::new();
    // a key set twice keeps its later value here; `entries_from_yaml` refuses it first
    let _ = flatten_into("", v, &mut out);
    out
}

/// Flatten `v` into dotted keys; `Err(key)` for the first key set twice (the later
/// value is kept in `out`, and the walk goes on).
fn flatten_into(
    prefix: &str,
    v: &Value,
    out: &mut BTreeMap<String, Value>,
) -> std::result::Result<(), String> {
    let mut first_dup = Ok(());
    match v {
        Value::Mapping(m) if !m.is_empty() || prefix.is_empty() => {
            for (k, val) in m {
                let k = scalar_text(k);
                let key = if prefix.is_empty() {
                    k
                } else {
                    format!("{prefix}.{k}")
                };
                let r = flatten_into(&key, val, out);
                if first_dup.is_ok() {
                    first_dup = r;
                }
            }
        }
        _ => {
            if out.insert(prefix.to_string(), v.clone()).is_some() {
                first_dup = Err(prefix.to_string());
            }
        }
    }
    first_dup
}

/// The first dotted key that `v` sets twice (e.g. `friction: {mu_c: …}` and
/// `friction.mu_c: …` in one section), if any.
fn key_set_twice(v: &Value) -> Option<String> {
    let mut out = BTreeMap::new();
    flatten_into("", v, &mut out).err()
}

fn scalar_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Bool(b) => b.to_string(),
        Value::Number(n) => n.to_string(),
        other => serde_yaml_ng::to_string(other)
            .unwrap_or_default()
            .trim()
            .to_string(),
    }
}

/// Rebuild the nested tree from dotted keys.
fn unflatten(flat: &BTreeMap<String, Value>) -> Value {
    let mut root = Mapping::new();
    for (key, v) in flat {
        let parts: Vec<&str> = key.split('.').collect();
        insert_path(&mut root, &parts, v.clone());
    }
    Value::Mapping(root)
}

fn insert_path(map: &mut Mapping, parts: &[&str], v: Value) {
    let k = Value::String(parts[0].to_string());
    if parts.len() == 1 {
        map.insert(k, v);
        return;
    }
    let child = map
        .entry(k)
        .or_insert_with(|| Value::Mapping(Mapping::new()));
    if !matches!(child, Value::Mapping(_)) {
        *child = Value::Mapping(Mapping::new());
    }
    if let Value::Mapping(m) = child {
        insert_path(m, &parts[1..], v);
    }
}

/// Read the `ros__parameters` of `node` from a params file's text. `origin` names the
/// file in errors. Sections for other nodes are ignored, as ROS does; `/**` applies to
/// every node.
pub fn entries_from_yaml(text: &str, origin: &Path, node: &str) -> Result<Vec<Entry>> {
    let file_err = |message: String| Error::ParamFile {
        path: origin.to_path_buf(),
        message,
    };
    let doc: Value = serde_yaml_ng::from_str(text).map_err(|e| file_err(format!("{e}")))?;
    let Value::Mapping(top) = doc else {
        return Err(file_err(format!(
            "expected a ROS 2 params file (`{node}: ros__parameters: …`), found no mapping at the top"
        )));
    };
    let mut out = Vec::new();
    let mut matched = false;
    for (k, v) in &top {
        let name = scalar_text(k);
        if !node_matches(&name, node) {
            continue;
        }
        matched = true;
        let Value::Mapping(inner) = v else {
            return Err(file_err(format!("`{name}` must hold `ros__parameters:`")));
        };
        let Some(params) = inner.get(Value::String("ros__parameters".into())) else {
            let keys: Vec<String> = inner.keys().map(scalar_text).collect();
            return Err(file_err(format!(
                "`{name}` has no `ros__parameters:` (found {})",
                keys.join(", ")
            )));
        };
        if let Some(key) = key_set_twice(params) {
            return Err(file_err(format!(
                "`{key}` is given twice in `{name}` (nested and as a dotted name, or both \
                 dotted); give it once"
            )));
        }
        for (key, val) in flatten_value(params) {
            if key.is_empty() {
                continue;
            }
            out.push((key, val, origin.display().to_string()));
        }
    }
    if !matched {
        let names: Vec<String> = top.keys().map(scalar_text).collect();
        return Err(file_err(format!(
            "no section for node `{node}` (found {}); a ROS 2 params file starts with `{node}:` (or `/**:` for any node name) then `ros__parameters:`",
            names.join(", ")
        )));
    }
    Ok(out)
}

fn node_matches(name: &str, node: &str) -> bool {
    let name = name.trim_start_matches('/');
    name == "**" || name == node || name.rsplit('/').next() == Some(node)
}

/// Parse `NAME:=VALUE` as `--ros-args -p` does; VALUE is read as a YAML scalar or list.
pub fn entry_from_override(arg: &str) -> Result<Entry> {
    let Some((name, value)) = arg.split_once(":=") else {
        return Err(Error::Override {
            arg: arg.to_string(),
            message: "expected NAME:=VALUE (for example friction.mu_c:=0.1)".into(),
        });
    };
    let name = name.trim();
    if name.is_empty() {
        return Err(Error::Override {
            arg: arg.to_string(),
            message: "the parameter name is empty".into(),
        });
    }
    let v: Value = if value.trim().is_empty() {
        Value::String(String::new())
    } else {
        serde_yaml_ng::from_str(value).unwrap_or_else(|_| Value::String(value.to_string()))
    };
    Ok((name.to_string(), v, "-p".to_string()))
}

/// The text of a params (or study) file, refused beyond
/// [`knee_core::limits::PARAMS`].
pub fn read_param_text(path: &Path) -> Result<String> {
    knee_core::limits::PARAMS
        .read_text(path)
        .map_err(|e| match e {
            knee_core::Error::Io { source, .. } => Error::ParamFile {
                path: path.to_path_buf(),
                message: format!("cannot read: {source}"),
            },
            other => other.into(),
        })
}

/// Load parameters: defaults, then each file in order, then each override in order.
pub fn load(files: &[impl AsRef<Path>], overrides: &[String], node: &str) -> Result<Params> {
    let mut entries = Vec::new();
    for f in files {
        let path = f.as_ref();
        let text = read_param_text(path)?;
        entries.extend(entries_from_yaml(&text, path, node)?);
    }
    for o in overrides {
        entries.push(entry_from_override(o)?);
    }
    apply(&Params::default(), entries)
}

/// Apply user entries on top of `base`, checking names, types and values.
pub fn apply(base: &Params, entries: Vec<Entry>) -> Result<Params> {
    let defaults = flatten_value(&serde_yaml_ng::to_value(base).expect("params serialise"));
    let mut flat = defaults.clone();
    for (key, value, _origin) in entries {
        let Some(default) = defaults.get(&key) else {
            return Err(unknown_key(&key, &defaults));
        };
        let value = coerce(&key, default, value)?;
        flat.insert(key, value);
    }
    let tree = unflatten(&flat);
    // The physics sections first, on their own: serde loses the path of an error inside
    // the flattened `Params::sim`, and the message must name the key.
    let sim: SimParams = read_tree(sim_part(&tree))?;
    let mut params: Params = read_tree(tree)?;
    params.sim = sim;
    params.validate()?;
    Ok(params)
}

/// Deserialise a tree; an error names the dotted key and what is allowed.
fn read_tree<T: serde::de::DeserializeOwned>(tree: Value) -> Result<T> {
    serde_path_to_error::deserialize(tree).map_err(|e| {
        let key = e.path().to_string();
        Error::param(key, clean_serde_message(&e.inner().to_string()))
    })
}

/// The top-level entries of `tree` that are sections of [`SimParams`].
fn sim_part(tree: &Value) -> Value {
    let sections = serde_yaml_ng::to_value(SimParams::default()).expect("params serialise");
    let (Value::Mapping(all), Value::Mapping(names)) = (tree, &sections) else {
        return Value::Mapping(Mapping::new());
    };
    Value::Mapping(
        all.iter()
            .filter(|(k, _)| names.contains_key(*k))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect(),
    )
}

/// Make the value's type match the default's: integers become doubles where the
/// parameter is a double; anything else of the wrong type is an error.
fn coerce(key: &str, default: &Value, value: Value) -> Result<Value> {
    let kind = |v: &Value| match v {
        Value::Null => "nothing",
        Value::Bool(_) => "a bool",
        Value::Number(n) if n.is_f64() => "a double",
        Value::Number(_) => "an integer",
        Value::String(_) => "a string",
        Value::Sequence(_) => "a list",
        Value::Mapping(_) => "a group of parameters",
        Value::Tagged(_) => "a tagged value",
    };
    let ok = match (default, &value) {
        (Value::Number(d), Value::Number(v)) => {
            if d.is_f64() {
                let x = v.as_f64().unwrap_or(f64::NAN);
                return Ok(Value::Number(serde_yaml_ng::Number::from(x)));
            }
            !v.is_f64()
        }
        // YAML reads a number beyond the range of a double (`1e400`) as text
        (Value::Number(d), Value::String(t))
            if d.is_f64() && t.trim().parse::<f64>().is_ok_and(|x| x.is_infinite()) =>
        {
            return Err(Error::param(
                key,
                format!(
                    "{} is beyond the range of a double (magnitude up to {:e})",
                    t.trim(),
                    f64::MAX
                ),
            ));
        }
        (Value::Bool(_), Value::Bool(_)) => true,
        (Value::String(_), Value::String(_)) => true,
        // Enum names and paths are strings; a bare number given for a string is text.
        (Value::String(_), Value::Number(n)) => {
            return Ok(Value::String(n.to_string()));
        }
        (Value::Sequence(d), Value::Sequence(v)) => {
            // Lengths of fixed-size arrays are checked by serde when the tree is read.
            let template = d.first().cloned().unwrap_or(Value::Null);
            let items = v
                .iter()
                .enumerate()
                .map(|(i, x)| coerce(&format!("{key}[{i}]"), &template, x.clone()))
                .collect::<Result<Vec<_>>>()?;
            return Ok(Value::Sequence(items));
        }
        (Value::Null, _) => true,
        _ => false,
    };
    if ok {
        Ok(value)
    } else {
        Err(Error::param(
            key,
            format!(
                "expected {}, got {} ({})",
                kind(default),
                kind(&value),
                serde_yaml_ng::to_string(&value).unwrap_or_default().trim()
            ),
        ))
    }
}

fn unknown_key(key: &str, valid: &BTreeMap<String, Value>) -> Error {
    // A group name used as a value: `friction: 0.1`.
    let prefix = format!("{key}.");
    let mut children: Vec<&str> = Vec::new();
    for k in valid.keys().filter_map(|k| k.strip_prefix(&prefix)) {
        let first = k.split('.').next().unwrap_or(k);
        if !children.contains(&first) {
            children.push(first);
        }
    }
    if !children.is_empty() {
        let example = valid
            .keys()
            .filter_map(|k| k.strip_prefix(&prefix))
            .find(|k| !k.contains('.'))
            .unwrap_or(children[0]);
        return Error::param(
            key,
            format!(
                "is a group of parameters, not a value; set one of its members, e.g. `{key}.{example}`; members: {}",
                children.join(", ")
            ),
        );
    }
    let nearest = nearest_names(key, valid.keys().map(|s| s.as_str()));
    let hint = if nearest.is_empty() {
        let groups: std::collections::BTreeSet<&str> = valid
            .keys()
            .map(|k| k.split('.').next().unwrap_or(""))
            .collect();
        format!(
            "valid names start with one of: {}",
            groups.into_iter().collect::<Vec<_>>().join(", ")
        )
    } else {
        format!("did you mean {}?", nearest.join(" or "))
    };
    Error::param(key, format!("unknown parameter; {hint}"))
}

/// The valid names closest to `key`: by edit distance on the whole dotted name and on
/// the last component (so `mu_k` finds `friction.mu_c`, `frition.mu_c` finds it too).
pub fn nearest_names<'a>(key: &str, valid: impl Iterator<Item = &'a str>) -> Vec<String> {
    let leaf = key.rsplit('.').next().unwrap_or(key);
    let mut scored: Vec<(f64, &str)> = valid
        .map(|v| {
            let vleaf = v.rsplit('.').next().unwrap_or(v);
            let whole = strsim::normalized_damerau_levenshtein(key, v);
            let part = strsim::normalized_damerau_levenshtein(leaf, vleaf) * 0.9;
            (whole.max(part), v)
        })
        .filter(|(s, _)| *s >= 0.55)
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(b.1)));
    scored
        .into_iter()
        .take(3)
        .map(|(_, v)| format!("`{v}`"))
        .collect()
}

fn clean_serde_message(m: &str) -> String {
    // serde says "unknown variant `A9`, expected one of `A1`, `A2`"; keep it, but say
    // "allowed" the way the other messages do.
    m.replace("unknown variant", "unknown value")
        .replace("expected one of", "allowed:")
}
