//! Heartbeats from every worker to the master, over UDP beside MPI, so that the master
//! notices a worker it can no longer reach.
//!
//! **Why.** A worker whose process dies is noticed at once (its supervisor, rank 0's
//! pidfd watcher, Hydra: [`super::liveness`]). A worker whose *link* goes down (a cable, a
//! switch port, `ip link set eth0 down` on an emulated host) is alive and silent: TCP
//! retransmits for minutes, Hydra sees nothing, and the master waits in a collective for
//! ever. MPI offers no timeout on a collective, and in `Funneled` mode no second thread may
//! call MPI, so the master cannot probe its workers through MPI. Instead each worker sends
//! a small datagram to the master every [`PERIOD`] from a thread of its own (it keeps
//! beating while the rank renders or waits in MPI); the master's watcher declares a rank
//! lost after [`LOST_AFTER`] of silence, names it with its host, and the job ends with the
//! last periodic checkpoint intact (the same path as a dead process).
//!
//! The datagrams take the network the ranks use: rank 0 binds one UDP port on every
//! address (`0.0.0.0`) and broadcasts its port and IPv4 addresses at start-up; a worker
//! sends each beat to each of them, so it reaches rank 0 over whichever address is on its
//! network (the loopback when both run on one host, the host's link otherwise). A beat is
//! 12 bytes: a magic word, a job nonce (rank 0's pid, so that an older job's late beats are
//! ignored) and the rank.

use super::Mpi;
use mpi::traits::*;
use std::net::{Ipv4Addr, SocketAddrV4, UdpSocket};
use std::time::Duration;

/// How often a worker beats.
pub const PERIOD: Duration = Duration::from_millis(250);

/// Silence after which the master declares a worker lost: 16 missed beats, long enough
/// that a loaded machine's scheduling delays (milliseconds) never trip it, short enough
/// that a lost worker is named well within 10 s.
pub const LOST_AFTER: Duration = Duration::from_secs(4);

/// `PTLB` in ASCII.
const MAGIC: u32 = 0x5054_4c42;

/// Addresses of rank 0 broadcast at start-up (more are dropped).
const MAX_ADDRS: usize = 16;

/// Rank 0's end: the socket the beats arrive on.
pub struct Listener {
    pub socket: UdpSocket,
    nonce: u32,
}

impl Listener {
    /// Waits up to `timeout` for one beat; returns the sending rank.
    pub fn receive(&self, timeout: Duration) -> Option<i32> {
        let _ = self
            .socket
            .set_read_timeout(Some(timeout.max(Duration::from_millis(1))));
        let mut b = [0u8; 16];
        let (n, _) = self.socket.recv_from(&mut b).ok()?;
        decode(&b[..n], self.nonce)
    }
}

fn encode(nonce: u32, rank: i32) -> [u8; 12] {
    let mut b = [0u8; 12];
    b[..4].copy_from_slice(&MAGIC.to_le_bytes());
    b[4..8].copy_from_slice(&nonce.to_le_bytes());
    b[8..].copy_from_slice(&rank.to_le_bytes());
    b
}

fn decode(b: &[u8], nonce: u32) -> Option<i32> {
    if b.len() != 12 {
        return None;
    }
    let word = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    (word(0) == MAGIC && word(4) == nonce).then(|| word(8) as i32)
}

/// This host's IPv4 addresses, the loopback last (`getifaddrs(3)`).
fn local_addresses() -> Vec<Ipv4Addr> {
    let mut out = Vec::new();
    let mut head: *mut libc::ifaddrs = std::ptr::null_mut();
    // SAFETY: getifaddrs fills `head` with a list freed below by freeifaddrs; each node's
    // `ifa_addr` is null or points to a sockaddr whose family says its type.
    unsafe {
        if libc::getifaddrs(&mut head) != 0 {
            return vec![Ipv4Addr::LOCALHOST];
        }
        let mut p = head;
        while !p.is_null() {
            let a = (*p).ifa_addr;
            if !a.is_null() && (*a).sa_family as i32 == libc::AF_INET {
                let sin = &*(a as *const libc::sockaddr_in);
                out.push(Ipv4Addr::from(u32::from_be(sin.sin_addr.s_addr)));
            }
            p = (*p).ifa_next;
        }
        libc::freeifaddrs(head);
    }
    out.sort_by_key(|a| a.is_loopback());
    out.dedup();
    if !out.iter().any(|a| a.is_loopback()) {
        out.push(Ipv4Addr::LOCALHOST);
    }
    out
}

/// Collective: rank 0 binds the beats' socket and tells every worker where it is; each
/// worker starts beating. Returns rank 0's listener (`None` on workers, and on rank 0 if
/// no UDP socket can be bound: then only dead processes are named, with a warning).
pub fn start(mpi: &Mpi) -> Option<Listener> {
    // [ok, port_lo, port_hi, n, nonce (4), addrs (4 each)]
    let mut msg = [0u8; 8 + 4 * MAX_ADDRS];
    let mut listener = None;
    if mpi.rank == 0 {
        match UdpSocket::bind(SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, 0)) {
            Ok(socket) => {
                let port = socket.local_addr().map(|a| a.port()).unwrap_or(0);
                let nonce = std::process::id();
                let addrs = local_addresses();
                let n = addrs.len().min(MAX_ADDRS);
                msg[0] = 1;
                msg[1..3].copy_from_slice(&port.to_le_bytes());
                msg[3] = n as u8;
                msg[4..8].copy_from_slice(&nonce.to_le_bytes());
                for (i, a) in addrs.iter().take(n).enumerate() {
                    msg[8 + 4 * i..12 + 4 * i].copy_from_slice(&a.octets());
                }
                listener = Some(Listener { socket, nonce });
            }
            Err(e) => eprintln!(
                "warning: no UDP socket for the workers' heartbeats ({e}); a worker whose \
                 link goes down is not noticed"
            ),
        }
    }
    mpi.world.process_at_rank(0).broadcast_into(&mut msg[..]);
    if mpi.rank != 0 && msg[0] == 1 {
        let port = u16::from_le_bytes([msg[1], msg[2]]);
        let nonce = u32::from_le_bytes([msg[4], msg[5], msg[6], msg[7]]);
        let targets: Vec<SocketAddrV4> = (0..msg[3] as usize)
            .map(|i| {
                let o = &msg[8 + 4 * i..12 + 4 * i];
                SocketAddrV4::new(Ipv4Addr::new(o[0], o[1], o[2], o[3]), port)
            })
            .collect();
        let beat = encode(nonce, mpi.rank);
        let spawned = std::thread::Builder::new()
            .name("ptlab-mpi-beat".into())
            .spawn(move || {
                let Ok(socket) = UdpSocket::bind(SocketAddrV4::new(Ipv4Addr::UNSPECIFIED, 0))
                else {
                    return;
                };
                loop {
                    // Unreachable targets (rank 0's other networks) fail or vanish;
                    // the one on this host's network arrives.
                    for t in &targets {
                        let _ = socket.send_to(&beat, t);
                    }
                    std::thread::sleep(PERIOD);
                }
            });
        if let Err(e) = spawned {
            eprintln!(
                "warning: rank {}: cannot start its heartbeat ({e})",
                mpi.rank
            );
        }
    }
    listener
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Property: a beat decodes to its rank under its own job's nonce only, and anything
    /// else (another nonce, a truncated or foreign datagram) is ignored.
    #[test]
    fn beats_round_trip_and_foreign_datagrams_are_ignored() {
        let b = encode(77, 5);
        assert_eq!(decode(&b, 77), Some(5));
        assert_eq!(decode(&b, 78), None);
        assert_eq!(decode(&b[..11], 77), None);
        assert_eq!(decode(b"hello, world", 77), None);
    }

    /// Property: the addresses a worker beats to include the loopback (so that ranks on
    /// one host reach rank 0), after every other address of this host.
    #[test]
    fn local_addresses_end_with_the_loopback() {
        let a = local_addresses();
        assert!(a.last().unwrap().is_loopback(), "{a:?}");
    }
}
