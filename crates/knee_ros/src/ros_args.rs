//! The `--ros-args` block, as rcl reads it, and ROS 2 name resolution and remapping.
//!
//! ```text
//! knee_sim node --ros-args -p publish_rate:=100 --params-file p.yaml \
//!     -r /knee/femur_load:=/opensim/load -r __node:=left_knee -r __ns:=/left --
//! ```
//!
//! Understood inside the block: `-p`/`--param NAME:=VALUE`, `--params-file FILE`,
//! `-r`/`--remap [NODE:]FROM:=TO` (including `__node`/`__name` and `__ns`),
//! `--log-level LEVEL`, `-e`/`--enclave /NAME` (see [`crate::security`]),
//! `--enable-rosout-logs`/`--disable-rosout-logs`,
//! `--enable-stdout-logs`/`--disable-stdout-logs`; the block ends at `--` or at the end
//! of the arguments. Anything else is an error naming the argument.
//!
//! Names: a name without a leading `/` is relative to the node's namespace
//! (`knee/femur_pose` in namespace `/left` is `/left/knee/femur_pose`); `~/x` is private
//! (`/ns/node/x`). Remapping rules compare fully resolved names.

use std::path::PathBuf;

/// What a `--ros-args` block said.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-p NAME:=VALUE`, in order.
    pub params: Vec<String>,
    /// `--params-file FILE`, in order.
    pub params_files: Vec<PathBuf>,
    /// Topic remapping rules `(from, to)` as given (resolved later against the namespace).
    pub remaps: Vec<(String, String)>,
    /// `-r __node:=NAME`.
    pub node_name: Option<String>,
    /// `-r __ns:=/NS`.
    pub namespace: Option<String>,
    /// `--log-level LEVEL` (debug, info, warn, error, fatal).
    pub log_level: Option<String>,
    /// `--disable-rosout-logs` gives false.
    pub rosout: Option<bool>,
    /// `--disable-stdout-logs` gives false.
    pub stdout: Option<bool>,
    /// `-e`/`--enclave /NAME`: the SROS2 enclave (see [`crate::security`]).
    pub enclave: Option<String>,
}

/// Parse the arguments that follow `--ros-args` (the `--` that ends the block, if
/// given, must not be included). `node` is the node's default name, for node-prefixed
/// rules (`knee_sim:__ns:=/x`, `other_node:a:=b` is ignored).
pub fn parse(args: &[String], node: &str) -> Result<RosArgs, String> {
    let mut out = RosArgs::default();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = |flag: &str| -> Result<String, String> {
            it.next()
                .cloned()
                .ok_or_else(|| format!("--ros-args: `{flag}` needs a value"))
        };
        match a.as_str() {
            "-p" | "--param" => {
                let v = value(a)?;
                if !v.contains(":=") {
                    return Err(format!(
                        "--ros-args: `{a} {v}`: expected NAME:=VALUE (e.g. friction.mu_c:=0.1)"
                    ));
                }
                out.params.push(v);
            }
            "--params-file" => out.params_files.push(PathBuf::from(value(a)?)),
            "-r" | "--remap" => {
                let v = value(a)?;
                let Some((from, to)) = v.split_once(":=") else {
                    return Err(format!(
                        "--ros-args: `{a} {v}`: expected FROM:=TO (e.g. /knee/femur_load:=/load)"
                    ));
                };
                // An optional `node_name:` prefix restricts the rule to that node.
                let (target, from) = match from.split_once(':') {
                    Some((n, f)) => (Some(n), f),
                    None => (None, from),
                };
                if target.is_some_and(|n| n != node) {
                    continue;
                }
                if from.is_empty() || to.is_empty() {
                    return Err(format!("--ros-args: `{a} {v}`: empty name"));
                }
                match from {
                    "__node" | "__name" => out.node_name = Some(to.to_string()),
                    "__ns" => out.namespace = Some(to.to_string()),
                    _ => out.remaps.push((from.to_string(), to.to_string())),
                }
            }
            "--log-level" => {
                let v = value(a)?;
                let level = v.rsplit(':').next().unwrap_or(&v).to_ascii_lowercase();
                if !["debug", "info", "warn", "error", "fatal"].contains(&level.as_str()) {
                    return Err(format!(
                        "--ros-args: log level `{v}`: allowed: debug, info, warn, error, fatal"
                    ));
                }
                out.log_level = Some(level);
            }
            "-e" | "--enclave" => out.enclave = Some(value(a)?),
            "--enable-rosout-logs" => out.rosout = Some(true),
            "--disable-rosout-logs" => out.rosout = Some(false),
            "--enable-stdout-logs" => out.stdout = Some(true),
            "--disable-stdout-logs" => out.stdout = Some(false),
            other => {
                return Err(format!(
                    "--ros-args: unknown argument `{other}`; understood: -p NAME:=VALUE, \
                     --params-file FILE, -r FROM:=TO, -r __node:=NAME, -r __ns:=/NS, \
                     --log-level LEVEL, --enclave /NAME, --enable/--disable-rosout-logs, \
                     --enable/--disable-stdout-logs, then `--`"
                ))
            }
        }
    }
    Ok(out)
}

/// Split a command line at `--ros-args`: the arguments before it plus those after the
/// block's `--`, and the block itself. Several blocks are concatenated.
pub fn split_command_line(args: &[String]) -> (Vec<String>, Vec<String>) {
    let mut rest = Vec::new();
    let mut block = Vec::new();
    let mut inside = false;
    for a in args {
        if inside {
            if a == "--" {
                inside = false;
            } else if a == "--ros-args" {
                // A new block starts; the previous one ended implicitly.
            } else {
                block.push(a.clone());
            }
        } else if a == "--ros-args" {
            inside = true;
        } else {
            rest.push(a.clone());
        }
    }
    (rest, block)
}

/// Check a node namespace (`/`, `/left`, `/a/b`); a missing leading slash is added, as
/// rcl does.
pub fn normalize_namespace(ns: &str) -> Result<String, String> {
    let ns = if ns.starts_with('/') {
        ns.to_string()
    } else {
        format!("/{ns}")
    };
    let ns = if ns.len() > 1 {
        ns.trim_end_matches('/').to_string()
    } else {
        ns
    };
    if ns != "/" {
        for tok in ns[1..].split('/') {
            check_token(tok).map_err(|e| format!("namespace `{ns}`: {e}"))?;
        }
    }
    Ok(ns)
}

/// Check a node name (`knee_sim`).
pub fn check_node_name(name: &str) -> Result<(), String> {
    check_token(name).map_err(|e| format!("node name `{name}`: {e}"))
}

fn check_token(tok: &str) -> Result<(), String> {
    let first = tok.chars().next().ok_or("empty name component")?;
    if !(first.is_ascii_alphabetic() || first == '_') {
        return Err(format!("`{tok}` must start with a letter or `_`"));
    }
    if let Some(c) = tok
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
    {
        return Err(format!(
            "`{tok}` has the character `{c}` (allowed: A-Z a-z 0-9 _)"
        ));
    }
    if tok.contains("__") {
        return Err(format!("`{tok}` has a repeated `_`"));
    }
    Ok(())
}

/// Resolve a topic name against a node's namespace and name: absolute names stay,
/// `~/x` becomes `/ns/node/x`, relative names get the namespace in front.
pub fn resolve(name: &str, namespace: &str, node: &str) -> String {
    let ns = if namespace == "/" { "" } else { namespace };
    if name.starts_with('/') {
        name.to_string()
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else if name == "~" {
        format!("{ns}/{node}")
    } else {
        format!("{ns}/{name}")
    }
}

/// Check a resolved topic name (`/knee/femur_pose`).
pub fn check_topic(name: &str) -> Result<(), String> {
    let Some(rest) = name.strip_prefix('/') else {
        return Err(format!("topic `{name}` is not absolute"));
    };
    for tok in rest.split('/') {
        check_token(tok).map_err(|e| format!("topic `{name}`: {e}"))?;
    }
    Ok(())
}

/// The node's topic names after namespace resolution and remapping.
#[derive(Debug, Clone, PartialEq)]
pub struct Names {
    pub namespace: String,
    pub node: String,
    rules: Vec<(String, String)>,
}

impl Names {
    /// Namespace and node name checked; remap rules resolved against them.
    pub fn new(namespace: &str, node: &str, remaps: &[(String, String)]) -> Result<Names, String> {
        let namespace = normalize_namespace(namespace)?;
        check_node_name(node)?;
        let mut rules = Vec::new();
        for (from, to) in remaps {
            let f = resolve(from, &namespace, node);
            let t = resolve(to, &namespace, node);
            check_topic(&f).map_err(|e| format!("remap `{from}:={to}`: {e}"))?;
            check_topic(&t).map_err(|e| format!("remap `{from}:={to}`: {e}"))?;
            rules.push((f, t));
        }
        Ok(Names {
            namespace,
            node: node.to_string(),
            rules,
        })
    }

    /// A topic's final name: resolved, then the first matching rule applied.
    pub fn topic(&self, name: &str) -> String {
        let r = resolve(name, &self.namespace, &self.node);
        self.rules
            .iter()
            .find(|(f, _)| *f == r)
            .map(|(_, t)| t.clone())
            .unwrap_or(r)
    }

    /// `/ns/node`.
    pub fn fully_qualified_node(&self) -> String {
        resolve("~", &self.namespace, &self.node)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn splits_and_parses_a_block() {
        let (rest, block) = split_command_line(&s(&[
            "--gait",
            "g.mcap",
            "--ros-args",
            "-p",
            "publish_rate:=100",
            "-r",
            "__node:=left",
            "-r",
            "__ns:=/legs",
            "-r",
            "knee/femur_load:=/load",
            "--params-file",
            "a.yaml",
            "--",
            "--duration",
            "3",
        ]));
        assert_eq!(rest, s(&["--gait", "g.mcap", "--duration", "3"]));
        let a = parse(&block, "knee_sim").unwrap();
        assert_eq!(a.params, ["publish_rate:=100"]);
        assert_eq!(a.params_files, [PathBuf::from("a.yaml")]);
        assert_eq!(a.node_name.as_deref(), Some("left"));
        assert_eq!(a.namespace.as_deref(), Some("/legs"));
        assert_eq!(
            a.remaps,
            [("knee/femur_load".to_string(), "/load".to_string())]
        );
    }

    #[test]
    fn rejects_what_it_does_not_understand() {
        assert!(parse(&s(&["-x"]), "knee_sim").is_err());
        assert!(parse(&s(&["-p", "novalue"]), "knee_sim").is_err());
        assert!(parse(&s(&["-r", "a"]), "knee_sim").is_err());
        assert!(parse(&s(&["-p"]), "knee_sim").is_err());
        // A rule for another node is ignored, one for this node applies.
        let a = parse(
            &s(&["-r", "other:a:=b", "-r", "knee_sim:__ns:=/x"]),
            "knee_sim",
        )
        .unwrap();
        assert!(a.remaps.is_empty());
        assert_eq!(a.namespace.as_deref(), Some("/x"));
    }

    #[test]
    fn resolves_and_remaps_names() {
        let n = Names::new(
            "/left",
            "knee",
            &[
                ("knee/femur_load".into(), "/opensim/load".into()),
                ("/tf".into(), "tf_knee".into()),
            ],
        )
        .unwrap();
        assert_eq!(n.topic("knee/femur_pose"), "/left/knee/femur_pose");
        assert_eq!(n.topic("knee/femur_load"), "/opensim/load");
        assert_eq!(n.topic("/tf"), "/left/tf_knee");
        assert_eq!(n.topic("/diagnostics"), "/diagnostics");
        assert_eq!(n.topic("~/events"), "/left/knee/events");
        assert_eq!(n.fully_qualified_node(), "/left/knee");
        let root = Names::new("/", "knee_sim", &[]).unwrap();
        assert_eq!(root.topic("knee/femur_pose"), "/knee/femur_pose");
        assert!(Names::new("/bad-ns", "n", &[]).is_err());
        assert!(Names::new("/", "9node", &[]).is_err());
        assert!(Names::new("/", "n", &[("a".into(), "b c".into())]).is_err());
        assert_eq!(normalize_namespace("legs/").unwrap(), "/legs");
    }
}
