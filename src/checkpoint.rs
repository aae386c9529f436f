//! Interrupted renders: rendering in sample passes, and checkpoints to resume from.
//!
//! **Why passes.** Resuming is exact only if the film always holds the *first N samples of
//! every pixel*: the kernel adds a pixel's samples one at a time in index order
//! ([`crate::film`]), so continuing with samples `N..target` on top of such a film gives
//! the very bits of an uninterrupted `0..target` render. A scheduler stopped in the middle
//! of a sample range leaves some pixels with more samples than others, so
//! [`render_passes`] splits the range into passes `[k0, k1)`; a pass either completes for
//! the whole image or is discarded by restoring a copy of the film taken before it.
//! Cancellation is cooperative ([`RenderJob::cancel`], checked between work units), so a
//! stopped pass ends within one work unit and its partial film is dropped.
//!
//! **Pass sizes** never change the image (only where the boundaries between sample ranges
//! lie, and the sum does not see them), so [`PassPlan`] is free to size them by time: it
//! starts at 1 spp and grows (at most doubling) towards passes of about
//! [`PassPlan::target_secs`], which bounds the work lost to an interrupt and the delay of a
//! periodic checkpoint, while keeping the per-pass costs (a film copy, a scheduler start,
//! a balanced-rows pilot) a small fraction of the render.
//!
//! **Checkpoints** ([`Checkpoint`]) hold the film's accumulators, the samples completed and
//! the [`JobIdentity`] — everything that decides the image's bits. A resume checks the
//! identity field by field and refuses a checkpoint of another job with a message naming
//! what differs. The scheduler and thread count are deliberately *not* part of it: the
//! image does not depend on them, so a render may resume on another machine shape.

use crate::film::Film;
use crate::sampler::Sampler;
use crate::sched::{RenderJob, RunStats, Scheduler};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// The format tag a checkpoint starts with; bumped whenever the layout changes, so an old
/// file is a clear error and never misread.
pub const FORMAT: &str = "ptlab-checkpoint/1";

/// What determines a render's bits: two renders with equal identities give bit-identical
/// images (under any scheduler and thread count).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct JobIdentity {
    /// FNV-1a over every file the scene read (16 hex digits).
    pub scene_hash: String,
    /// The `-D name=value` overrides, in command-line order (they change the scene without
    /// changing its files).
    pub defines: Vec<String>,
    /// The sampler's full description (name, randomisation, decorrelation, …).
    pub sampler: String,
    pub seed: u64,
    pub width: u32,
    pub height: u32,
    pub max_depth: i32,
    /// Target samples per pixel (the sampler may be built for it).
    pub spp: u32,
    /// A different build may trace different paths.
    pub crate_version: String,
}

impl JobIdentity {
    /// `field: checkpoint X, this command Y` for every field that differs.
    pub fn differences(&self, command: &JobIdentity) -> Vec<String> {
        let mut out = Vec::new();
        macro_rules! cmp {
            ($($f:ident),*) => {$(
                if self.$f != command.$f {
                    out.push(format!(
                        "{}: checkpoint {:?}, this command {:?}",
                        stringify!($f), self.$f, command.$f
                    ));
                }
            )*};
        }
        cmp!(
            scene_hash,
            defines,
            sampler,
            seed,
            width,
            height,
            max_depth,
            spp,
            crate_version
        );
        out
    }
}

/// A resumable render state: the film after `spp_completed` complete passes.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    pub format: String,
    pub identity: JobIdentity,
    /// Every pixel holds exactly samples `0..spp_completed`.
    pub spp_completed: u32,
    pub film: Film,
}

impl Checkpoint {
    pub fn new(identity: JobIdentity, spp_completed: u32, film: Film) -> Self {
        Checkpoint {
            format: FORMAT.into(),
            identity,
            spp_completed,
            film,
        }
    }

    /// Writes the checkpoint (postcard) through a temporary file and a rename, so a crash
    /// mid-write leaves the previous checkpoint intact.
    pub fn write(&self, path: &Path) -> crate::Result<()> {
        Self::write_parts(path, &self.identity, self.spp_completed, &self.film)
    }

    /// [`Checkpoint::write`] from borrowed parts, so a periodic checkpoint does not copy
    /// the film (serde encodes `&T` as `T`, so the bytes are a [`Checkpoint`]'s).
    pub fn write_parts(
        path: &Path,
        identity: &JobIdentity,
        spp_completed: u32,
        film: &Film,
    ) -> crate::Result<()> {
        #[derive(Serialize)]
        struct Parts<'a> {
            format: &'a str,
            identity: &'a JobIdentity,
            spp_completed: u32,
            film: &'a Film,
        }
        let parts = Parts {
            format: FORMAT,
            identity,
            spp_completed,
            film,
        };
        write_encoded(path, &parts)
    }

    /// Reads a checkpoint, checking its format tag and that its film is consistent.
    pub fn read(path: &Path) -> crate::Result<Checkpoint> {
        let (bytes, format) = read_tagged(path)?;
        let bad = |what: String| crate::Error::Format {
            path: path.into(),
            what,
        };
        if format != FORMAT {
            return Err(bad(format!(
                "checkpoint format `{format}`, this build reads `{FORMAT}`"
            )));
        }
        let ck: Checkpoint =
            postcard::from_bytes(&bytes).map_err(|e| bad(format!("corrupt checkpoint ({e})")))?;
        let (w, h) = (ck.film.width, ck.film.height);
        if ck.film.pixels.len() != w as usize * h as usize
            || (w, h) != (ck.identity.width, ck.identity.height)
            || ck.spp_completed > ck.identity.spp
        {
            return Err(bad(format!(
                "inconsistent checkpoint: {}x{} film with {} pixels for a {}x{} job, {} of {} spp",
                w,
                h,
                ck.film.pixels.len(),
                ck.identity.width,
                ck.identity.height,
                ck.spp_completed,
                ck.identity.spp
            )));
        }
        Ok(ck)
    }

    /// Refuses a checkpoint of another job, naming every field that differs.
    pub fn check_identity(&self, command: &JobIdentity, path: &Path) -> crate::Result<()> {
        let diff = self.identity.differences(command);
        if diff.is_empty() {
            return Ok(());
        }
        Err(crate::Error::Invalid(format!(
            "{}: checkpoint is of a different job and cannot be resumed by this command ({})",
            path.display(),
            diff.join("; ")
        )))
    }
}

/// Chooses pass lengths by time: see the module documentation for why any choice is exact.
#[derive(Clone, Debug)]
pub struct PassPlan {
    /// Wanted duration of one pass, in seconds.
    pub target_secs: f64,
    /// Length of the next pass, in spp.
    next: u32,
}

impl PassPlan {
    /// A plan starting at 1 spp, aiming at passes of `target_secs`.
    pub fn new(target_secs: f64) -> Self {
        PassPlan {
            target_secs,
            next: 1,
        }
    }

    /// The next pass's length, at most `remaining` (≥ 1 when `remaining` ≥ 1).
    pub fn next_len(&self, remaining: u32) -> u32 {
        self.next.min(remaining)
    }

    /// Learns from a finished pass of `len` spp that took `secs`: the next pass is sized to
    /// take about `target_secs` at the measured rate, but never more than twice as long as
    /// this one (so a noisy short measurement cannot make a huge pass) and never below 1.
    pub fn record(&mut self, len: u32, secs: f64) {
        let len = len.max(1);
        let ideal = if secs > 0.0 {
            (len as f64 * self.target_secs / secs).floor()
        } else {
            f64::INFINITY
        };
        let cap = len.saturating_mul(2) as f64;
        self.next = ideal.clamp(1.0, cap) as u32;
    }
}

/// What [`render_passes`] did.
#[derive(Debug)]
pub struct PassReport {
    /// Every pixel of the film holds samples `0..spp_completed`.
    pub spp_completed: u32,
    /// A stop flag ([`RenderJob::finish`] or [`RenderJob::cancel`]) ended the render
    /// before the job's last sample.
    pub cancelled: bool,
    /// The pass in flight when [`RenderJob::cancel`] was set was discarded (false when
    /// the render stopped at a pass boundary).
    pub discarded_pass: bool,
    /// Passes completed in this call.
    pub passes: u32,
    /// The completed passes' statistics, merged: units of later passes are shifted by the
    /// time since the first pass started, kernel counters and wall time add up.
    pub stats: Option<RunStats>,
}

/// Renders `job.samples` into `film` (which must hold exactly samples
/// `0..job.samples.start`) as a sequence of whole-image passes sized by `plan`, calling
/// `after_pass(film, spp_completed)` after each completed pass (periodic checkpoints).
///
/// When the job's gentle stop flag ([`RenderJob::finish`]) is set, the pass in flight
/// completes and no further pass starts. When its cancel flag is set, the pass in flight is
/// discarded — the film is restored to its state before that pass. Either way the report
/// says `cancelled` and the film holds exactly samples `0..spp_completed`. Any other error
/// is returned as is.
pub fn render_passes<Sc: Scheduler, S: Sampler + ?Sized>(
    scheduler: &Sc,
    job: &RenderJob<'_, S>,
    film: &mut Film,
    plan: &mut PassPlan,
    mut after_pass: impl FnMut(&Film, u32) -> crate::Result<()>,
) -> crate::Result<PassReport> {
    let end = job.samples.end;
    let mut done = job.samples.start;
    let mut report = PassReport {
        spp_completed: done,
        cancelled: false,
        discarded_pass: false,
        passes: 0,
        stats: None,
    };
    let t0 = Instant::now();
    // One backup buffer for the whole render, refilled before each pass.
    let mut backup = film.clone();
    while done < end {
        if job.cancelled() || job.finishing() {
            report.cancelled = true;
            break;
        }
        let len = plan.next_len(end - done);
        backup.pixels.copy_from_slice(&film.pixels);
        let offset_ns = t0.elapsed().as_nanos() as u64;
        let t = Instant::now();
        match scheduler.render(&job.with_samples(done..done + len), film) {
            Ok(stats) => {
                plan.record(len, t.elapsed().as_secs_f64());
                done += len;
                report.spp_completed = done;
                report.passes += 1;
                merge_stats(&mut report.stats, stats, offset_ns);
                after_pass(film, done)?;
            }
            Err(crate::Error::Cancelled { .. }) => {
                film.pixels.copy_from_slice(&backup.pixels);
                report.cancelled = true;
                report.discarded_pass = true;
                break;
            }
            Err(e) => return Err(e),
        }
    }
    Ok(report)
}

fn merge_stats(acc: &mut Option<RunStats>, mut pass: RunStats, offset_ns: u64) {
    let Some(acc) = acc else {
        *acc = Some(pass);
        return;
    };
    for u in &mut pass.units {
        u.start_ns += offset_ns;
        u.end_ns += offset_ns;
    }
    acc.units.append(&mut pass.units);
    acc.kernel.add(&pass.kernel);
    acc.wall_ns = acc.wall_ns.max(offset_ns + pass.wall_ns);
}

/// Encodes `parts` (postcard) and writes them through a temporary file and a rename, so a
/// crash mid-write leaves the previous checkpoint intact. Shared by this checkpoint and
/// the MPI jobs checkpoint (`sched::mpi::job_checkpoint`).
pub fn write_encoded<T: Serialize>(path: &Path, parts: &T) -> crate::Result<()> {
    let bytes = postcard::to_stdvec(parts).map_err(|e| crate::Error::Format {
        path: path.into(),
        what: format!("cannot encode checkpoint: {e}"),
    })?;
    crate::film::write_atomic(path, |tmp| {
        std::fs::write(tmp, &bytes).map_err(|e| crate::Error::io(path, e))
    })
}

/// A checkpoint file's bytes and its format tag. The tag is the first field of every ptlab
/// checkpoint, so it decodes whatever the rest's layout, and a reader can name the kind
/// of checkpoint it was given before decoding the rest.
pub fn read_tagged(path: &Path) -> crate::Result<(Vec<u8>, String)> {
    let bytes = std::fs::read(path).map_err(|e| crate::Error::io(path, e))?;
    let (format, _): (String, _) =
        postcard::take_from_bytes(&bytes).map_err(|e| crate::Error::Format {
            path: path.into(),
            what: format!("not a ptlab checkpoint ({e})"),
        })?;
    Ok((bytes, format))
}
