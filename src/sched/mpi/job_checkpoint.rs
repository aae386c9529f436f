//! The master–worker master's checkpoint: the jobs completed so far and their pixels.
//!
//! **Why per job, not per sample pass.** A master–worker job is a region of pixels
//! rendered for the whole sample range ([`super::jobs`]), so a completed job's pixels hold
//! exactly the bits an uninterrupted render gives them, whoever rendered them. A resume
//! therefore only has to skip the completed jobs: the film it starts from already holds
//! their final accumulators, and every other pixel is still empty. This differs from the
//! single-process [`crate::checkpoint::Checkpoint`] (whole-image sample passes), so the
//! two formats have different tags and neither resumes the other's file.
//!
//! The identity is the single-process [`JobIdentity`] plus the job shape (which decides
//! what a job id means). Files are written through a temporary file and a rename
//! ([`crate::film::write_atomic`]), so a master killed mid-write leaves the previous
//! checkpoint intact.

use super::jobs::JobShape;
use crate::checkpoint::JobIdentity;
use crate::film::Film;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The format tag the file starts with; bumped whenever the layout changes.
pub const FORMAT: &str = "ptlab-mpi-jobs-checkpoint/1";

/// Completed master–worker jobs of one render.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct JobsCheckpoint {
    pub format: String,
    pub identity: JobIdentity,
    pub shape: JobShape,
    /// Number of jobs of the render (`JobShape::split` of the identity's film and shape).
    pub jobs: u32,
    /// Ids of the completed jobs, ascending.
    pub completed: Vec<u32>,
    /// Completed jobs' pixels hold their final accumulators; all other pixels are empty.
    pub film: Film,
}

impl JobsCheckpoint {
    /// Writes the checkpoint from borrowed parts (postcard, temp file + rename), so a
    /// periodic write does not copy the film. `done[j]` says whether job `j` is complete.
    pub fn write_parts(
        path: &Path,
        identity: &JobIdentity,
        shape: JobShape,
        done: &[bool],
        film: &Film,
    ) -> crate::Result<()> {
        #[derive(Serialize)]
        struct Parts<'a> {
            format: &'a str,
            identity: &'a JobIdentity,
            shape: JobShape,
            jobs: u32,
            completed: Vec<u32>,
            film: &'a Film,
        }
        let parts = Parts {
            format: FORMAT,
            identity,
            shape,
            jobs: done.len() as u32,
            completed: (0..done.len() as u32)
                .filter(|&j| done[j as usize])
                .collect(),
            film,
        };
        crate::checkpoint::write_encoded(path, &parts)
    }

    /// Reads a checkpoint, checking its format tag and that its jobs and film agree with
    /// its identity.
    pub fn read(path: &Path) -> crate::Result<JobsCheckpoint> {
        let (bytes, format) = crate::checkpoint::read_tagged(path)?;
        let bad = |what: String| crate::Error::Format {
            path: path.into(),
            what,
        };
        if format == crate::checkpoint::FORMAT {
            return Err(bad(format!(
                "this is a single-process checkpoint (`{format}`); an MPI master–worker \
                 render resumes only its own checkpoints (`{FORMAT}`): resume it without \
                 mpiexec and an mpi-* scheduler"
            )));
        }
        if format != FORMAT {
            return Err(bad(format!(
                "checkpoint format `{format}`, this build reads `{FORMAT}`"
            )));
        }
        let ck: JobsCheckpoint =
            postcard::from_bytes(&bytes).map_err(|e| bad(format!("corrupt checkpoint ({e})")))?;
        let (w, h) = (ck.film.width, ck.film.height);
        let n = ck.shape.split(ck.identity.width, ck.identity.height).len();
        if ck.film.pixels.len() != w as usize * h as usize
            || (w, h) != (ck.identity.width, ck.identity.height)
            || ck.jobs as usize != n
            || ck.completed.windows(2).any(|p| p[0] >= p[1])
            || ck.completed.last().is_some_and(|&j| j as usize >= n)
        {
            return Err(bad(format!(
                "inconsistent checkpoint: {w}x{h} film with {} pixels for a {}x{} job; \
                 {} completed of {} jobs recorded, {n} jobs of shape {}",
                ck.film.pixels.len(),
                ck.identity.width,
                ck.identity.height,
                ck.completed.len(),
                ck.jobs,
                ck.shape
            )));
        }
        Ok(ck)
    }

    /// Refuses a checkpoint of another job, naming every field that differs. A guided
    /// `shape` (`--job guided[:MIN]`) resumes a guided checkpoint of the same MIN made for
    /// any rank count ([`JobShape::resumes`]).
    pub fn check_job(
        &self,
        command: &JobIdentity,
        shape: JobShape,
        path: &Path,
    ) -> crate::Result<()> {
        let mut diff = self.identity.differences(command);
        if !shape.resumes(self.shape) {
            diff.push(format!(
                "job shape: checkpoint {}, this command {shape}",
                self.shape
            ));
        }
        if diff.is_empty() {
            return Ok(());
        }
        Err(crate::Error::Invalid(format!(
            "{}: checkpoint is of a different job and cannot be resumed by this command ({})",
            path.display(),
            diff.join("; ")
        )))
    }

    /// `done[j]` for every job.
    pub fn done(&self) -> Vec<bool> {
        let mut d = vec![false; self.jobs as usize];
        for &j in &self.completed {
            d[j as usize] = true;
        }
        d
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn identity() -> JobIdentity {
        JobIdentity {
            scene_hash: "0123456789abcdef".into(),
            defines: vec![],
            sampler: "independent".into(),
            seed: 1,
            width: 10,
            height: 7,
            max_depth: 5,
            spp: 16,
            crate_version: "x".into(),
        }
    }

    /// Property: a written checkpoint reads back with the same completed jobs and film
    /// bits, and a checkpoint of another spp or job shape is refused naming the field.
    #[test]
    fn round_trips_and_refuses_other_jobs() {
        let d = std::env::temp_dir().join(format!("ptlab-jobs-ckpt-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("a.ckpt");
        let shape = JobShape::Rows(3);
        let mut film = Film::new(10, 7);
        film.pixels[4].add(crate::math::Rgb::new(0.25, 1.0, 3.0));
        let done = [true, false, true];
        JobsCheckpoint::write_parts(&p, &identity(), shape, &done, &film).unwrap();
        let ck = JobsCheckpoint::read(&p).unwrap();
        assert_eq!(ck.completed, vec![0, 2]);
        assert_eq!(ck.done(), done);
        assert_eq!(ck.film.hash(), film.hash());
        ck.check_job(&identity(), shape, &p).unwrap();
        let other = JobIdentity {
            spp: 32,
            ..identity()
        };
        let e = ck.check_job(&other, shape, &p).unwrap_err().to_string();
        assert!(e.contains("spp: checkpoint 16, this command 32"), "{e}");
        let e = ck
            .check_job(&identity(), JobShape::Rows(2), &p)
            .unwrap_err()
            .to_string();
        assert!(e.contains("job shape"), "{e}");
        // A wrong job count for the shape is refused as inconsistent.
        JobsCheckpoint::write_parts(&p, &identity(), shape, &[true, false], &film).unwrap();
        let e = JobsCheckpoint::read(&p).unwrap_err().to_string();
        assert!(e.contains("inconsistent"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }
}
