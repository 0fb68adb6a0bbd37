//! ROS 2 security (SROS2) environment, as rcl reads it, and what knee_sim does with it.
//!
//! rcl turns DDS Security on when `ROS_SECURITY_ENABLE=true`; it then looks for the
//! node's enclave (`--ros-args --enclave /NAME`, or `ROS_SECURITY_ENCLAVE_OVERRIDE`) under
//! `ROS_SECURITY_KEYSTORE`. With `ROS_SECURITY_STRATEGY=Enforce` a node that cannot be
//! secured does not start; with `Permissive` (rcl's default) it runs unsecured.
//!
//! knee_sim's DDS stack (rustdds through ros2-client, built without its `security`
//! feature) cannot authenticate, encrypt or check permissions. So:
//!
//! | `ROS_SECURITY_ENABLE` | `ROS_SECURITY_STRATEGY` | knee_sim |
//! |---|---|---|
//! | unset or not `true` | — | runs (unsecured, as every ROS 2 node then does) |
//! | `true` | `Enforce` | refuses to start (exit 2), never silently unsecured |
//! | `true` | `Permissive` or unset | runs unsecured and says so in its log |

/// What the environment asks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Security {
    /// Security off: nothing to do.
    Off,
    /// Security requested permissively: run, unsecured, with this warning.
    Unsecured(String),
}

/// Decide from the environment (`var` reads one variable) and the `--enclave` argument.
/// `Err` is the one-line reason to refuse to start.
pub fn check(
    var: impl Fn(&str) -> Option<String>,
    enclave: Option<&str>,
) -> Result<Security, String> {
    let enabled = var("ROS_SECURITY_ENABLE").is_some_and(|v| v == "true");
    if !enabled {
        return Ok(Security::Off);
    }
    let strategy = var("ROS_SECURITY_STRATEGY").unwrap_or_default();
    let enclave = enclave
        .map(str::to_string)
        .or_else(|| var("ROS_SECURITY_ENCLAVE_OVERRIDE"))
        .unwrap_or_else(|| "/".into());
    let keystore = var("ROS_SECURITY_KEYSTORE").unwrap_or_else(|| "(unset)".into());
    match strategy.as_str() {
        "Enforce" => Err(format!(
            "ROS_SECURITY_ENABLE=true with ROS_SECURITY_STRATEGY=Enforce asks for DDS Security \
             (enclave {enclave}, keystore {keystore}), which knee_sim cannot provide (its DDS \
             stack is built without SROS2 support); refusing to start unsecured. Run without \
             ROS_SECURITY_ENABLE, or with ROS_SECURITY_STRATEGY=Permissive to run unsecured \
             knowingly"
        )),
        "" | "Permissive" => Ok(Security::Unsecured(format!(
            "ROS_SECURITY_ENABLE=true (Permissive): knee_sim cannot secure DDS (no SROS2 \
             support), so this node runs UNSECURED; enclave {enclave} and keystore {keystore} \
             are not used"
        ))),
        other => Err(format!(
            "ROS_SECURITY_STRATEGY={other}: allowed Enforce or Permissive (as rcl reads it)"
        )),
    }
}

/// [`check`] on the process environment.
pub fn check_env(enclave: Option<&str>) -> Result<Security, String> {
    check(|k| std::env::var(k).ok(), enclave)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env<'a>(pairs: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
        move |k| {
            pairs
                .iter()
                .find(|(n, _)| *n == k)
                .map(|(_, v)| v.to_string())
        }
    }

    #[test]
    fn enforce_refuses_permissive_warns_off_is_off() {
        assert_eq!(check(env(&[]), None), Ok(Security::Off));
        assert_eq!(
            check(env(&[("ROS_SECURITY_ENABLE", "false")]), Some("/k")),
            Ok(Security::Off)
        );
        let e = check(
            env(&[
                ("ROS_SECURITY_ENABLE", "true"),
                ("ROS_SECURITY_STRATEGY", "Enforce"),
                ("ROS_SECURITY_KEYSTORE", "/ks"),
            ]),
            Some("/knee"),
        )
        .unwrap_err();
        assert!(
            e.contains("refusing to start unsecured") && e.contains("/knee") && e.contains("/ks"),
            "{e}"
        );
        match check(env(&[("ROS_SECURITY_ENABLE", "true")]), None) {
            Ok(Security::Unsecured(w)) => assert!(w.contains("UNSECURED"), "{w}"),
            other => panic!("{other:?}"),
        }
        assert!(check(
            env(&[
                ("ROS_SECURITY_ENABLE", "true"),
                ("ROS_SECURITY_STRATEGY", "enforce")
            ]),
            None
        )
        .is_err());
    }
}
