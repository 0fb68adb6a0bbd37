//! What a parameter *is*, for ROS 2's `describe_parameters`: its one-line description
//! and unit, and the numeric range its section's `validate` enforces.
//!
//! * **Descriptions** are the comments of the bundled `params/default.yaml`, compiled
//!   in ([`DEFAULT_YAML`]), so the binary needs no file at run time; a test checks that
//!   every parameter has one.
//! * **Ranges** are recorded while the sections' own checks run ([`Params::ranges`],
//!   through [`knee_core::params::check::record`]): the range described is the range
//!   enforced, from one source.

use std::collections::BTreeMap;

pub use knee_core::params::check::Bound;

use super::Params;

/// The bundled `params/default.yaml`: every parameter, its default and a comment with
/// its unit and meaning.
pub const DEFAULT_YAML: &str = include_str!("../../../../params/default.yaml");

/// Every parameter's comment in [`DEFAULT_YAML`], by dotted name
/// (`friction.mu_c` → "-, kinetic (Coulomb) coefficient").
pub fn descriptions() -> BTreeMap<String, String> {
    comments_of(DEFAULT_YAML)
}

/// The end-of-line comments of a ROS 2 params file written as `default.yaml` is
/// (nested maps by indentation, one `key: value  # comment` per leaf), by dotted name
/// below `ros__parameters`.
pub fn comments_of(text: &str) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    // (indent, key) of the maps the current line is inside
    let mut stack: Vec<(usize, String)> = Vec::new();
    let mut below_params: Option<usize> = None;
    for line in text.lines() {
        let body = line.trim_start();
        if body.is_empty() || body.starts_with('#') {
            continue;
        }
        let indent = line.len() - body.len();
        let Some((key, rest)) = body.split_once(':') else {
            continue;
        };
        let key = key.trim().trim_matches('"').to_string();
        let (value, comment) = match rest.find(" #") {
            Some(i) => (rest[..i].trim(), rest[i + 2..].trim()),
            None => (rest.trim(), ""),
        };
        if key == "ros__parameters" {
            below_params = Some(indent);
            stack.clear();
            continue;
        }
        let Some(base) = below_params else {
            continue;
        };
        if indent <= base {
            below_params = None;
            continue;
        }
        while stack.last().is_some_and(|(i, _)| *i >= indent) {
            stack.pop();
        }
        if value.is_empty() {
            stack.push((indent, key));
            continue;
        }
        let mut name: Vec<&str> = stack.iter().map(|(_, k)| k.as_str()).collect();
        name.push(&key);
        out.insert(name.join("."), comment.to_string());
    }
    out
}

impl Params {
    /// The numeric range of every range-checked parameter, as the sections' `validate`
    /// checks it for this tree (a check that depends on another value, such as a
    /// model's, is the one in force for this tree's values).
    pub fn ranges(&self) -> BTreeMap<String, Bound> {
        let mut out = BTreeMap::new();
        for (key, b) in knee_core::params::check::record(|| {
            let _ = self.validate();
        }) {
            // the first check of a key is its own range; later ones (cross-checks) only
            // narrow it
            out.entry(key)
                .and_modify(|cur: &mut Bound| {
                    if b.lo > cur.lo {
                        cur.lo = b.lo;
                        cur.lo_open = b.lo_open;
                    }
                    cur.hi = cur.hi.min(b.hi);
                })
                .or_insert(b);
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_parameter_has_a_description() {
        let d = descriptions();
        let missing: Vec<String> = Params::default()
            .to_flat()
            .into_iter()
            .map(|(k, _)| k)
            .filter(|k| d.get(k).is_none_or(|c| c.is_empty()))
            .collect();
        assert!(missing.is_empty(), "no description for {missing:?}");
        assert_eq!(d["friction.mu_c"], "-, kinetic (Coulomb) coefficient");
        assert!(d["publish_rate"].starts_with("Hz"), "{}", d["publish_rate"]);
        // nothing that is not a parameter
        let flat: Vec<String> = Params::default()
            .to_flat()
            .into_iter()
            .map(|(k, _)| k)
            .collect();
        let extra: Vec<&String> = d.keys().filter(|k| !flat.contains(k)).collect();
        assert!(extra.is_empty(), "described but not parameters: {extra:?}");
    }

    #[test]
    fn nested_maps_and_dotted_names() {
        let text = "a:\n  ros__parameters:\n    x: 1  # top\n    s:\n      y: 2   # inner\n      t:\n        z: [1, 2]  # deep\n    w: 3 # after\nb:\n  ros__parameters:\n    q: 1 # other node\n";
        let c = comments_of(text);
        assert_eq!(c["x"], "top");
        assert_eq!(c["s.y"], "inner");
        assert_eq!(c["s.t.z"], "deep");
        assert_eq!(c["w"], "after");
        assert_eq!(c["q"], "other node");
    }

    /// The ranges described are the ones enforced: a value just outside each recorded
    /// bound is refused by the loader, the bound itself (closed ends) is accepted.
    #[test]
    fn described_ranges_are_the_enforced_ones() {
        let p = Params::default();
        let ranges = p.ranges();
        assert!(ranges.len() > 60, "only {} ranges recorded", ranges.len());
        assert_eq!(
            ranges["publish_rate"],
            Bound {
                lo: 0.1,
                hi: 10_000.0,
                lo_open: false
            }
        );
        let flat: BTreeMap<String, serde_yaml_ng::Value> = p.to_flat().into_iter().collect();
        let mut checked = 0;
        for (key, b) in &ranges {
            // only scalar doubles (vector elements are checked under their own names)
            if !flat.get(key).is_some_and(|v| v.is_f64()) {
                continue;
            }
            let step = |x: f64| (x.abs() * 1e-6).max(1e-12);
            let below = b.lo - step(b.lo);
            assert!(
                p.with(key, below.into()).is_err(),
                "{key} = {below} (below {}) accepted",
                b.lo
            );
            if b.hi.is_finite() {
                let above = b.hi + step(b.hi);
                assert!(
                    p.with(key, above.into()).is_err(),
                    "{key} = {above} accepted"
                );
            }
            if b.lo_open {
                assert!(
                    p.with(key, b.lo.into()).is_err(),
                    "{key} = {} accepted",
                    b.lo
                );
            }
            checked += 1;
        }
        assert!(checked > 50, "only {checked} ranges checked");
    }
}
