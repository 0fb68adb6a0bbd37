//! Network safety: DDS discovery multicasts (239.255.0.1) on every interface it finds,
//! so every process that opens a DDS participant in this project's tests runs in a
//! private network namespace that has only loopback (`launch_scripts/netns.sh`).
//!
//! The interfaces are read from `/proc/self/net/dev`, which shows the calling process's
//! network namespace. (`/sys/class/net` does not: it shows the namespace of whoever
//! mounted sysfs, so inside `unshare -n` it still lists the host's interfaces.)

use std::fmt;

/// The network interfaces of the calling process's network namespace, by name.
pub fn interfaces() -> std::io::Result<Vec<String>> {
    let text = std::fs::read_to_string("/proc/self/net/dev")?;
    Ok(parse_proc_net_dev(&text))
}

/// The interface names of a `/proc/net/dev` text (two header lines, then
/// `name: counters…` per interface).
pub fn parse_proc_net_dev(text: &str) -> Vec<String> {
    text.lines()
        .skip(2)
        .filter_map(|l| l.split_once(':').map(|(n, _)| n.trim().to_string()))
        .filter(|n| !n.is_empty())
        .collect()
}

/// A network namespace that is not loopback-only.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NotLoopbackOnly {
    /// The interfaces other than `lo` (empty with `error` set when they could not be read).
    pub interfaces: Vec<String>,
    /// Why the interfaces could not be read, if they could not.
    pub error: Option<String>,
}

impl fmt::Display for NotLoopbackOnly {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.error {
            Some(e) => write!(
                f,
                "cannot list the network interfaces (/proc/self/net/dev): {e}"
            ),
            None => write!(
                f,
                "network interfaces other than loopback are present ({}); run inside a \
                 loopback-only network namespace: launch_scripts/netns.sh CMD ARGS",
                self.interfaces.join(", ")
            ),
        }
    }
}

impl std::error::Error for NotLoopbackOnly {}

/// Ok when the only network interface is `lo` (DDS traffic cannot leave the machine).
pub fn ensure_loopback_only() -> Result<(), NotLoopbackOnly> {
    match interfaces() {
        Ok(all) => {
            let others: Vec<String> = all.into_iter().filter(|n| n != "lo").collect();
            if others.is_empty() {
                Ok(())
            } else {
                Err(NotLoopbackOnly {
                    interfaces: others,
                    error: None,
                })
            }
        }
        Err(e) => Err(NotLoopbackOnly {
            interfaces: Vec::new(),
            error: Some(e.to_string()),
        }),
    }
}

/// The guard every test that opens a DDS participant calls first. True: go on. When a
/// real interface is present it panics if the environment has `CI=true` (a loud
/// failure), and otherwise prints why and returns false (the test skips).
pub fn test_guard(test: &str) -> bool {
    match ensure_loopback_only() {
        Ok(()) => true,
        Err(e) => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("{test}: refusing to open a DDS participant: {e}");
            }
            eprintln!("{test}: SKIPPED, refusing to open a DDS participant: {e}");
            false
        }
    }
}

/// What [`restrict_udp_sockets_to_loopback`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LoopbackSockets {
    /// UDP sockets restricted to `lo` by this call.
    pub restricted: usize,
    /// UDP sockets that already were.
    pub already: usize,
}

/// Restrict every IPv4 and IPv6 UDP socket of this process to the loopback device
/// (`SO_BINDTODEVICE lo`): datagrams that arrive on another interface are not
/// delivered to them, and what they send leaves by `lo` only.
///
/// Why this way: the DDS stack (rustdds 0.15) binds its discovery and traffic sockets
/// to 0.0.0.0 whatever the allowed networks say, and offers no option for the bind
/// address; `localhost_only` then only changed the advertised locators. A socket bound
/// to a device keeps its address and port (`ss -uanp` shows `0.0.0.0%lo:7400`), so
/// DDS works as before over loopback and nothing else reaches it. The sockets are
/// found in `/proc/self/fd`; call this after the participant and its readers and
/// writers exist. Linux ≥ 5.7 allows it without privileges for a socket not yet bound
/// to a device; an error names the socket it could not restrict.
#[cfg(target_os = "linux")]
pub fn restrict_udp_sockets_to_loopback() -> std::io::Result<LoopbackSockets> {
    let mut out = LoopbackSockets::default();
    for entry in std::fs::read_dir("/proc/self/fd")? {
        let Some(fd) = entry?
            .file_name()
            .to_str()
            .and_then(|n| n.parse::<libc::c_int>().ok())
        else {
            continue;
        };
        if !is_udp_socket(fd) {
            continue;
        }
        let mut dev = [0u8; libc::IFNAMSIZ];
        let mut len = dev.len() as libc::socklen_t;
        // SAFETY: `dev` is a writable buffer of `len` bytes; `fd` is an open socket of
        // this process (a closed one makes the call fail, which is handled).
        let r = unsafe {
            libc::getsockopt(
                fd,
                libc::SOL_SOCKET,
                libc::SO_BINDTODEVICE,
                dev.as_mut_ptr().cast(),
                &mut len,
            )
        };
        if r == 0 && len > 0 && dev[0] != 0 {
            if dev.starts_with(b"lo\0") {
                out.already += 1;
                continue;
            }
            return Err(std::io::Error::other(format!(
                "UDP socket fd {fd} is bound to device {}",
                String::from_utf8_lossy(&dev[..len as usize]).trim_end_matches('\0')
            )));
        }
        let lo = b"lo\0";
        // SAFETY: `lo` is a NUL-terminated interface name of the length passed.
        let r = unsafe {
            libc::setsockopt(
                fd,
                libc::SOL_SOCKET,
                libc::SO_BINDTODEVICE,
                lo.as_ptr().cast(),
                lo.len() as libc::socklen_t,
            )
        };
        if r != 0 {
            let e = std::io::Error::last_os_error();
            return Err(std::io::Error::new(
                e.kind(),
                format!("SO_BINDTODEVICE lo on UDP socket fd {fd}: {e}"),
            ));
        }
        out.restricted += 1;
    }
    Ok(out)
}

/// Not Linux: nothing is restricted (the caller says so).
#[cfg(not(target_os = "linux"))]
pub fn restrict_udp_sockets_to_loopback() -> std::io::Result<LoopbackSockets> {
    Err(std::io::Error::other(
        "restricting sockets to the loopback device is implemented for Linux only",
    ))
}

#[cfg(target_os = "linux")]
fn is_udp_socket(fd: libc::c_int) -> bool {
    let opt = |name: libc::c_int| -> Option<libc::c_int> {
        let mut v: libc::c_int = 0;
        let mut len = std::mem::size_of::<libc::c_int>() as libc::socklen_t;
        // SAFETY: `v` is a c_int and `len` its size; a non-socket fd fails (ENOTSOCK).
        let r = unsafe {
            libc::getsockopt(
                fd,
                libc::SOL_SOCKET,
                name,
                (&mut v as *mut libc::c_int).cast(),
                &mut len,
            )
        };
        (r == 0).then_some(v)
    };
    opt(libc::SO_TYPE) == Some(libc::SOCK_DGRAM)
        && matches!(
            opt(libc::SO_DOMAIN),
            Some(libc::AF_INET) | Some(libc::AF_INET6)
        )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_proc_net_dev() {
        let text = "Inter-|   Receive                            |  Transmit\n \
 face |bytes    packets errs drop fifo frame compressed multicast|bytes\n    \
lo: 1000 10 0 0 0 0 0 0 1000 10 0 0 0 0 0 0\n  eth0: 5 1 0 0 0 0 0 0 5 1 0 0 0 0 0 0\n";
        assert_eq!(parse_proc_net_dev(text), ["lo", "eth0"]);
    }

    #[test]
    #[cfg(target_os = "linux")]
    fn udp_sockets_of_the_process_are_restricted_to_lo_and_tcp_ones_left_alone() {
        use std::os::fd::AsRawFd;
        let udp = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        let tcp = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let r = match restrict_udp_sockets_to_loopback() {
            Ok(r) => r,
            // an old kernel without unprivileged SO_BINDTODEVICE: nothing to check here
            Err(e) if e.kind() == std::io::ErrorKind::PermissionDenied => return,
            Err(e) => panic!("{e}"),
        };
        assert!(r.restricted + r.already >= 1, "{r:?}");
        let dev = |fd: libc::c_int| {
            let mut d = [0u8; libc::IFNAMSIZ];
            let mut len = d.len() as libc::socklen_t;
            let rc = unsafe {
                libc::getsockopt(
                    fd,
                    libc::SOL_SOCKET,
                    libc::SO_BINDTODEVICE,
                    d.as_mut_ptr().cast(),
                    &mut len,
                )
            };
            assert_eq!(rc, 0);
            String::from_utf8_lossy(&d[..len as usize])
                .trim_end_matches('\0')
                .to_string()
        };
        assert_eq!(dev(udp.as_raw_fd()), "lo");
        assert_eq!(dev(tcp.as_raw_fd()), "", "TCP sockets are not touched");
        // a second call finds it restricted already and leaves it so
        let again = restrict_udp_sockets_to_loopback().unwrap();
        assert!(again.already >= 1, "{again:?}");
        assert_eq!(dev(udp.as_raw_fd()), "lo");
        // the restricted socket still talks over loopback
        let peer = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        udp.send_to(b"hi", peer.local_addr().unwrap()).unwrap();
        let mut b = [0u8; 4];
        peer.set_read_timeout(Some(std::time::Duration::from_secs(2)))
            .unwrap();
        assert_eq!(peer.recv(&mut b).unwrap(), 2);
    }
}
