//! The `netns` profile of `scaling` (issue #14, item 4): MPI master–worker runs on emulated
//! hosts (`scripts/netns-cluster`, one rank per network namespace, TCP over veths shaped by
//! `tc`), one link setting at a time, each run set beside the simulator's prediction for the
//! same link — the validation of the simulator's α–β network model ([`ptlab::sim::Network`]).
//!
//! What the simulator is given, per run: the run's own job durations (its `--stats` units
//! as the cost map, so the ranks' rendering speed on the shared cores is measured, not
//! modelled: the link is the variable), the protocol and job shape, and the link: α = half
//! the median MPI round trip of an 8-byte message between two hosts
//! (`scripts/netns-pingpong.c`, measured after every `up`), β = the tbf rate (bits / 8; the
//! TCP/IP and UCX headers on the wire are not modelled). The kernel of this machine has no
//! `sch_netem`, so no latency can be added: every link is the veths' native latency at a
//! shaped rate.
//!
//! Messages and bytes are counted as `sched::mpi::CommStats` counts them — payload of the
//! messages every worker sent or received (the one-byte finish broadcasts of
//! `blocking-rounds` are not counted) — summed over the workers; the simulator counts the
//! same way. The bytes each host's veth carried (`netns-cluster run`: headers, the scene
//! broadcast, start-up and heartbeats included) are recorded beside them.

use anyhow::{Context, Result, bail};
use ptlab::sim::measured::Measured as Trace;
use ptlab::sim::{Cluster, CostMap, Costs, Job, JobShape, LocalCosts, Network, Policy, Protocol};
use std::path::{Path, PathBuf};
use std::process::Command;

/// Namespace prefix of the experiment's emulated hosts (distinct from the tests' `ptlab`).
pub const PREFIX: &str = "ptscal";

/// An emulated cluster that is taken down when dropped (also after an error).
pub struct Hosts {
    script: PathBuf,
    pub link: String,
    /// α: half the MPI round trip of 8 bytes, s.
    pub latency_s: f64,
}

impl Hosts {
    /// `netns-cluster up hosts --link "rate R"` and the link's measured latency.
    pub fn up(root: &Path, hosts: u32, link: &str, tmp: &Path) -> Result<Hosts> {
        let script = root.join("scripts/netns-cluster");
        let mut h = Hosts {
            script,
            link: link.to_string(),
            latency_s: f64::NAN,
        };
        h.down();
        let out = h
            .cmd()
            .args(["up", &hosts.to_string(), "--link", link])
            .output()
            .context("running scripts/netns-cluster up")?;
        if !out.status.success() {
            bail!(
                "netns-cluster up {hosts} --link `{link}` failed: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        h.latency_s = h.ping(root, tmp)?;
        Ok(h)
    }

    fn cmd(&self) -> Command {
        let mut c = Command::new(&self.script);
        c.env("PTLAB_NETNS_PREFIX", PREFIX);
        c
    }

    fn down(&self) {
        let _ = self.cmd().arg("down").output();
    }

    /// `netns-cluster run --hosts 0,…,ranks−1 --` followed by mpiexec's arguments.
    pub fn launcher(&self, ranks: u32) -> Command {
        let hosts: Vec<String> = (0..ranks).map(|i| i.to_string()).collect();
        let mut c = self.cmd();
        c.args(["run", "--hosts", &hosts.join(","), "--"]);
        c
    }

    /// Half the median round trip of an 8-byte MPI message between hosts 0 and 1.
    fn ping(&self, root: &Path, tmp: &Path) -> Result<f64> {
        let exe = tmp.join("netns-pingpong");
        if !exe.exists() {
            let out = Command::new("mpicc.mpich")
                .arg("-O2")
                .arg("-o")
                .arg(&exe)
                .arg(root.join("scripts/netns-pingpong.c"))
                .output()
                .context("compiling scripts/netns-pingpong.c with mpicc.mpich")?;
            if !out.status.success() {
                bail!(
                    "mpicc.mpich scripts/netns-pingpong.c: {}",
                    String::from_utf8_lossy(&out.stderr)
                );
            }
        }
        let out = self
            .launcher(2)
            .args(["-n", "2"])
            .arg(&exe)
            .output()
            .context("running the ping-pong")?;
        let text = String::from_utf8_lossy(&out.stdout);
        text.lines()
            .find_map(|l| l.strip_prefix("half_rtt_s "))
            .and_then(|v| v.trim().parse().ok())
            .with_context(|| {
                format!(
                    "ping-pong over `{}` printed no `half_rtt_s` ({}): {text} {}",
                    self.link,
                    out.status,
                    String::from_utf8_lossy(&out.stderr)
                )
            })
    }
}

impl Drop for Hosts {
    fn drop(&mut self) {
        self.down();
    }
}

/// The shaped rate of a `--link` (`rate 50mbit`), bytes per second.
pub fn rate_bytes_per_s(link: &str) -> Result<f64> {
    let words: Vec<&str> = link.split_whitespace().collect();
    let Some(r) = words
        .iter()
        .position(|w| *w == "rate")
        .and_then(|i| words.get(i + 1))
    else {
        bail!("netns link `{link}`: expected `rate R` (tbf; this kernel has no sch_netem)");
    };
    let r = r.to_ascii_lowercase();
    let (num, mult) = [("gbit", 1e9), ("mbit", 1e6), ("kbit", 1e3), ("bit", 1.0)]
        .iter()
        .find_map(|(s, m)| r.strip_suffix(s).map(|n| (n.to_string(), *m)))
        .with_context(|| {
            format!("netns link `{link}`: rate `{r}` needs gbit, mbit, kbit or bit")
        })?;
    let v: f64 = num
        .parse()
        .with_context(|| format!("netns link `{link}`: rate `{r}`"))?;
    Ok(v * mult / 8.0)
}

/// Σ over hosts of the bytes each host's veth sent (`netns-cluster run`'s stderr lines
/// `… sent N bytes, received M bytes over its veth`).
pub fn veth_bytes(stderr: &str) -> u64 {
    stderr
        .lines()
        .filter(|l| l.ends_with("over its veth"))
        .filter_map(|l| {
            let after = l.split(" sent ").nth(1)?;
            after.split(' ').next()?.parse::<u64>().ok()
        })
        .sum()
}

/// What the workers exchanged, as their `CommStats` count it (module docs).
#[derive(Clone, Copy, Debug, Default)]
pub struct Comm {
    pub messages: u64,
    pub bytes: u64,
    pub rounds: u64,
}

pub fn comm_of(stats: &serde_json::Value) -> Comm {
    let mut c = Comm {
        rounds: stats["run"]["rounds"].as_u64().unwrap_or(0),
        ..Default::default()
    };
    for r in stats["ranks"].as_array().map_or(&[][..], |a| a.as_slice()) {
        if r["rank"].as_i64().unwrap_or(0) == 0 {
            continue;
        }
        let n = |k: &str| r[k].as_f64().unwrap_or(0.0) as u64;
        c.messages += n("messages_sent") + n("messages_received");
        c.bytes += n("bytes_sent") + n("bytes_received");
    }
    c
}

/// The simulator's prediction of a measured master–worker run (`stats`: its `--stats`
/// file) on a link of `latency_s`, `bytes_per_s` (module docs).
pub fn predict(
    stats: &Path,
    protocol: &str,
    job: &str,
    ranks: u32,
    threads: usize,
    latency_s: f64,
    bytes_per_s: f64,
) -> Result<ptlab::sim::Outcome> {
    let m = Trace::load(stats)?;
    let map = CostMap::from_units(m.width, m.height, m.spp, &m.units)
        .with_context(|| format!("cost map from {}", stats.display()))?;
    let costs = Costs::new(map, m.width, m.height, 1.0)?;
    let shape = parse_job(job)?;
    let mw = |protocol| Policy::MasterWorker {
        shape,
        protocol,
        prefetch: false,
        master_renders: false,
    };
    // CyclesPhi's master is a node of its own: `nodes` counts its clients.
    let (policy, nodes) = match protocol {
        "cyclesphi" => (
            Policy::CyclesPhi {
                shape,
                rows: ptlab::sim::RowLayout::Interleaved,
            },
            ranks as usize - 1,
        ),
        "blocking-rounds" => (mw(Protocol::BlockingRounds), ranks as usize),
        "async" => (mw(Protocol::Async), ranks as usize),
        _ => bail!("netns: no simulator model for protocol `{protocol}`"),
    };
    let network = Network {
        latency_s,
        link_bw: bytes_per_s,
        root_bw: bytes_per_s,
        // α is a measured end-to-end time, the endpoints' overheads included.
        overhead_s: 0.0,
        eager_limit: 64 * 1024,
    };
    let cluster = Cluster {
        nodes,
        threads,
        // The measured job durations already carry the shared cores' speed.
        cores_per_host: f64::INFINITY,
        ranks_per_host: 1,
        process_cores: f64::INFINITY,
        background: 0.0,
        network,
        local: LocalCosts::default(),
    };
    Ok(ptlab::sim::simulate(
        &policy,
        &costs,
        &Job::offline(m.spp),
        &cluster,
        false,
    )?)
}

fn parse_job(job: &str) -> Result<JobShape> {
    if let Some(n) = job.strip_prefix("rows:") {
        return Ok(JobShape::Rows(n.parse().context("--job rows:N")?));
    }
    if let Some((w, h)) = job.strip_prefix("tile:").and_then(|t| t.split_once('x')) {
        return Ok(JobShape::Tile(
            w.parse().context("--job tile:WxH")?,
            h.parse().context("--job tile:WxH")?,
        ));
    }
    bail!("--job `{job}`: expected rows:N or tile:WxH")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_and_veth_lines_parse() {
        assert_eq!(rate_bytes_per_s("rate 50mbit").unwrap(), 6.25e6);
        assert_eq!(rate_bytes_per_s("rate 1gbit").unwrap(), 1.25e8);
        assert!(rate_bytes_per_s("delay 20us").is_err());
        let err = "netns-cluster: ptscal-h0 (10.213.14.1) sent 100 bytes, received 7 bytes over its veth\n\
                   netns-cluster: ptscal-h1 (10.213.14.2) sent 23 bytes, received 9 bytes over its veth";
        assert_eq!(veth_bytes(err), 123);
    }
}
