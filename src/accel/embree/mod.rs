//! `embree`: Intel Embree 3 (Wald et al. 2014, "Embree: A Kernel Framework for Efficient
//! CPU Ray Tracing") — the CPU traversal Mitsuba 3, Cycles and OSPRay use, and so the rate
//! ptlab's own `wide` BVH is measured against. Behind the cargo feature `embree` (links
//! Debian's `libembree3`, installed by `scripts/setup-embree`).
//!
//! One triangle geometry over shared buffers (the scene's triangles in input order, so
//! Embree's `primID` is the global triangle index), built at Embree's default (medium)
//! quality with `RTC_SCENE_FLAG_ROBUST` (Embree's watertight-leaning triangle test, so a
//! ray through a shared edge is not lost between its two triangles). Analytic spheres stay
//! outside Embree, in [`super::Accel`]'s own sphere test, as for the other backends.
//!
//! **Packets.** Where the device traces 16-ray packets natively
//! (`RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED`: an AVX-512 build on an AVX-512 CPU), the
//! stream kernel's batches go to Embree as `rtcIntersect16` / `rtcOccluded16` packets
//! ([`EmbreeAccel::closest_packet`], [`EmbreeAccel::occluded_packet`]), as Mitsuba 3's
//! `llvm_ad_rgb` traces its wavefronts (`src/render/scene_embree.inl`), and single queries
//! go through a one-lane packet; elsewhere everything goes through `rtcIntersect1` /
//! `rtcOccluded1`. `Accel::describe` says which (`embree (3.13.5, ray16)` / `ray1`). The
//! contract is that a ray's answer never depends on its packet mates (images are a
//! function of the job, not of how the kernel batched it). With the context flag
//! `RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT` (used here) Embree 3.13's hybrid packet
//! intersector traces each valid lane on its own with its single-ray traversal
//! (`BVHNIntersectorKHybrid::intersect`, `single` = true: a loop of `intersect1` over the
//! lanes, kernels/bvh/bvh_intersector_hybrid.cpp), so a lane's result is its one-lane
//! packet's; the single queries use that same one-lane packet rather than `rtcIntersect1`
//! (a different primitive-intersector instantiation), so the two agree by construction, not
//! by test alone. `RTC_INTERSECT_CONTEXT_FLAG_COHERENT` (Embree's frustum packet traversal)
//! breaks this: it picked the other triangle of a shared edge, and hit where the lone ray
//! missed at `t = tmax`, on the rays of `tests/accel.rs` and of the test below — so it is
//! not used (it also cost more instructions per sample: +1 % on bunny_envmap, +10 % on
//! large-mesh; `docs/accel.md`).
//!
//! Embree's triangle test is its own Möller–Trumbore variant, so its `t` differs from the
//! other backends' in the last bits. [`EmbreeAccel::closest`] therefore re-measures the
//! triangle Embree found with ptlab's shared arithmetic ([`super::wide::triangle::Tri`],
//! obvhs' `RtTriangle` term for term): where `embree` and `wide` pick the same triangle they
//! report the same bits, and images differ between them only where they pick different
//! triangles (rays through edges). [`EmbreeAccel::closest_embree1`] (`rtcIntersect1`) is
//! Embree alone (the raw rate the `rays` experiment measures).

mod ffi;

use super::wide::triangle::Tri;
use obvhs::triangle::Triangle;
use std::ffi::c_void;
use std::sync::atomic::{AtomicI64, Ordering};

/// Bytes Embree reports allocating (its memory monitor callback), for `accel_bytes`.
struct MemoryCounter(AtomicI64);

unsafe extern "C" fn count_memory(ptr: *mut c_void, bytes: isize, _post: bool) -> bool {
    // SAFETY: `ptr` is the `MemoryCounter` registered with the device, which lives in a
    // `Box` owned by the `EmbreeAccel` that releases the device before dropping it.
    let counter = unsafe { &*(ptr as *const MemoryCounter) };
    counter.0.fetch_add(bytes as i64, Ordering::Relaxed);
    true
}

unsafe extern "C" {
    // rtcore_device.h: `void rtcSetDeviceMemoryMonitorFunction(RTCDevice,
    // RTCMemoryMonitorFunction, void* userPtr)`, `bool (*)(void* ptr, ssize_t bytes, bool post)`.
    fn rtcSetDeviceMemoryMonitorFunction(
        device: ffi::RTCDevice,
        monitor: Option<unsafe extern "C" fn(*mut c_void, isize, bool) -> bool>,
        user: *mut c_void,
    );
    // `ssize_t rtcGetDeviceProperty(RTCDevice, enum RTCDeviceProperty)`.
    fn rtcGetDeviceProperty(device: ffi::RTCDevice, prop: std::ffi::c_uint) -> isize;
}

/// An Embree device and a committed scene over one triangle mesh.
pub struct EmbreeAccel {
    device: ffi::RTCDevice,
    scene: ffi::RTCScene,
    /// The vertex buffer Embree reads (shared, not copied): 9 floats per triangle and one
    /// of padding, because Embree loads the last vertex with a 16-byte SSE read.
    vertices: Vec<f32>,
    /// `0, 1, 2, …`: triangle `i` is vertices `3i..3i+3`.
    indices: Vec<u32>,
    memory: Box<MemoryCounter>,
    /// Embree's version (`RTC_DEVICE_PROPERTY_VERSION`, e.g. 31305).
    version: isize,
    /// Whether the device traces 16-ray packets natively
    /// (`RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED`): then every query, single or batched,
    /// goes through `rtcIntersect16` / `rtcOccluded16`; otherwise through `rtcIntersect1` /
    /// `rtcOccluded1` (module doc, "Packets").
    ray16: bool,
}

/// Lanes of an Embree packet (`rtcIntersect16`).
pub const LANES: usize = 16;

/// Up to [`LANES`] rays in Embree's SoA layout ([`ffi::RTCRayHit16`]), filled lane by lane
/// with [`Packet::set`]; lanes not set trace nothing (the active mask leaves them out).
pub struct Packet {
    rh: ffi::RTCRayHit16,
}

impl Packet {
    /// All lanes empty: zero origin and direction, `tfar` −∞, no hit.
    #[inline]
    pub fn new() -> Packet {
        Packet {
            rh: ffi::RTCRayHit16 {
                ray: ffi::RTCRay16 {
                    org_x: [0.0; 16],
                    org_y: [0.0; 16],
                    org_z: [0.0; 16],
                    tnear: [0.0; 16],
                    dir_x: [0.0; 16],
                    dir_y: [0.0; 16],
                    dir_z: [0.0; 16],
                    time: [0.0; 16],
                    tfar: [f32::NEG_INFINITY; 16],
                    mask: [u32::MAX; 16],
                    id: [0; 16],
                    flags: [0; 16],
                },
                hit: ffi::RTCHit16 {
                    Ng_x: [0.0; 16],
                    Ng_y: [0.0; 16],
                    Ng_z: [0.0; 16],
                    u: [0.0; 16],
                    v: [0.0; 16],
                    primID: [ffi::RTC_INVALID_GEOMETRY_ID; 16],
                    geomID: [ffi::RTC_INVALID_GEOMETRY_ID; 16],
                    instID: [[ffi::RTC_INVALID_GEOMETRY_ID; 16]],
                },
            },
        }
    }

    /// Lane `i`: the ray `o + t·d`, `0 ≤ t ≤ tmax`.
    #[inline(always)]
    pub fn set(&mut self, i: usize, o: [f32; 3], d: [f32; 3], tmax: f32) {
        let r = &mut self.rh.ray;
        (r.org_x[i], r.org_y[i], r.org_z[i]) = (o[0], o[1], o[2]);
        (r.dir_x[i], r.dir_y[i], r.dir_z[i]) = (d[0], d[1], d[2]);
        r.tfar[i] = tmax;
    }

    #[inline(always)]
    fn origin(&self, i: usize) -> [f32; 3] {
        let r = &self.rh.ray;
        [r.org_x[i], r.org_y[i], r.org_z[i]]
    }

    #[inline(always)]
    fn direction(&self, i: usize) -> [f32; 3] {
        let r = &self.rh.ray;
        [r.dir_x[i], r.dir_y[i], r.dir_z[i]]
    }
}

impl Default for Packet {
    fn default() -> Self {
        Packet::new()
    }
}

/// The `valid` mask of `active`'s lanes.
#[inline(always)]
fn valid(active: u32) -> ffi::Valid16 {
    ffi::Valid16(std::array::from_fn(|i| -((active >> i & 1) as i32)))
}

// SAFETY: a committed Embree scene is immutable and Embree documents ray queries on it as
// thread-safe; the buffers it reads are owned here and never mutated after the commit.
unsafe impl Send for EmbreeAccel {}
unsafe impl Sync for EmbreeAccel {}

impl EmbreeAccel {
    /// Builds over non-empty `input` (BVH-space triangles); returns the scene and the
    /// identity leaf-order → input map (Embree's `primID` is the input index).
    pub fn build(input: &[Triangle]) -> Result<(EmbreeAccel, Vec<u32>), String> {
        let n = input.len();
        if n > (u32::MAX / 3) as usize {
            return Err(format!(
                "embree: {n} triangles exceed the 32-bit index buffer"
            ));
        }
        let mut vertices = Vec::with_capacity(9 * n + 1);
        for t in input {
            for v in [t.v0, t.v1, t.v2] {
                vertices.extend_from_slice(&[v.x, v.y, v.z]);
            }
        }
        vertices.push(0.0);
        let indices: Vec<u32> = (0..3 * n as u32).collect();
        let memory = Box::new(MemoryCounter(AtomicI64::new(0)));
        // SAFETY: plain Embree API calls in the documented order; every handle is checked
        // for null and released by `Drop` (or below, on failure); the shared buffers live
        // in the returned value for as long as the scene does.
        unsafe {
            let device = ffi::rtcNewDevice(std::ptr::null());
            if device.is_null() {
                let code = ffi::rtcGetDeviceError(std::ptr::null_mut());
                return Err(format!(
                    "embree: rtcNewDevice failed ({})",
                    error_name(code)
                ));
            }
            rtcSetDeviceMemoryMonitorFunction(
                device,
                Some(count_memory),
                &*memory as *const MemoryCounter as *mut c_void,
            );
            let version = rtcGetDeviceProperty(device, ffi::RTC_DEVICE_PROPERTY_VERSION);
            let ray16 =
                rtcGetDeviceProperty(device, ffi::RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED) != 0;
            let scene = ffi::rtcNewScene(device);
            let accel = EmbreeAccel {
                device,
                scene,
                vertices,
                indices,
                memory,
                version,
                ray16,
            };
            accel.check("rtcNewScene")?;
            ffi::rtcSetSceneFlags(scene, ffi::RTC_SCENE_FLAG_ROBUST);
            ffi::rtcSetSceneBuildQuality(scene, ffi::RTC_BUILD_QUALITY_MEDIUM);
            let geom = ffi::rtcNewGeometry(device, ffi::RTC_GEOMETRY_TYPE_TRIANGLE);
            accel.check("rtcNewGeometry")?;
            ffi::rtcSetSharedGeometryBuffer(
                geom,
                ffi::RTC_BUFFER_TYPE_VERTEX,
                0,
                ffi::RTC_FORMAT_FLOAT3,
                accel.vertices.as_ptr().cast(),
                0,
                12,
                3 * n,
            );
            ffi::rtcSetSharedGeometryBuffer(
                geom,
                ffi::RTC_BUFFER_TYPE_INDEX,
                0,
                ffi::RTC_FORMAT_UINT3,
                accel.indices.as_ptr().cast(),
                0,
                12,
                n,
            );
            ffi::rtcCommitGeometry(geom);
            ffi::rtcAttachGeometry(scene, geom);
            // The scene holds its own reference to the geometry.
            ffi::rtcReleaseGeometry(geom);
            accel.check("rtcCommitGeometry")?;
            ffi::rtcCommitScene(scene);
            accel.check("rtcCommitScene")?;
            let ids = (0..n as u32).collect();
            Ok((accel, ids))
        }
    }

    /// The device's pending error as `Err`, naming the call that raised it.
    fn check(&self, call: &str) -> Result<(), String> {
        // SAFETY: `device` is a live device handle.
        let code = unsafe { ffi::rtcGetDeviceError(self.device) };
        if code == ffi::RTC_ERROR_NONE && !self.scene.is_null() {
            Ok(())
        } else {
            Err(format!("embree: {call} failed ({})", error_name(code)))
        }
    }

    /// Embree's version as `major.minor.patch`.
    pub fn version(&self) -> String {
        let v = self.version;
        format!("{}.{}.{}", v / 10000, v / 100 % 100, v % 100)
    }

    /// Heap bytes: Embree's own allocations (its memory monitor) and the shared buffers.
    pub fn memory_bytes(&self) -> usize {
        let embree = self.memory.0.load(Ordering::Relaxed).max(0) as usize;
        embree + self.vertices.len() * 4 + self.indices.len() * 4
    }

    /// Whether queries go through Embree's 16-ray packets (`ray16`) or single rays (`ray1`).
    pub fn query_name(&self) -> &'static str {
        if self.ray16 { "ray16" } else { "ray1" }
    }

    /// Whether queries go through `rtcIntersect16` / `rtcOccluded16`.
    pub fn packets(&self) -> bool {
        self.ray16
    }

    #[inline(always)]
    fn ray(o: [f32; 3], d: [f32; 3], tmax: f32) -> ffi::RTCRay {
        ffi::RTCRay {
            org_x: o[0],
            org_y: o[1],
            org_z: o[2],
            tnear: 0.0,
            dir_x: d[0],
            dir_y: d[1],
            dir_z: d[2],
            time: 0.0,
            tfar: tmax,
            mask: u32::MAX,
            id: 0,
            flags: 0,
        }
    }

    /// Embree's closest hit with `0 ≤ t ≤ tmax`, as Embree measures it: `(t, triangle)`;
    /// through the same entry point as the batched queries (a one-lane packet where the
    /// device has 16-ray packets), so that it is the lane's answer in any packet.
    #[inline]
    pub fn closest_embree(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> Option<(f32, u32)> {
        if self.ray16 {
            let mut p = Packet::new();
            p.set(0, o, d, tmax);
            self.trace_packet(&mut p, 1);
            let (t, id) = (p.rh.ray.tfar[0], p.rh.hit.primID[0]);
            return (p.rh.hit.geomID[0] != ffi::RTC_INVALID_GEOMETRY_ID).then_some((t, id));
        }
        self.closest_embree1(o, d, tmax)
    }

    /// `rtcIntersect1` alone.
    #[inline]
    pub fn closest_embree1(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> Option<(f32, u32)> {
        let mut rh = ffi::RTCRayHit {
            ray: Self::ray(o, d, tmax),
            hit: ffi::RTCHit {
                Ng_x: 0.0,
                Ng_y: 0.0,
                Ng_z: 0.0,
                u: 0.0,
                v: 0.0,
                primID: ffi::RTC_INVALID_GEOMETRY_ID,
                geomID: ffi::RTC_INVALID_GEOMETRY_ID,
                instID: [ffi::RTC_INVALID_GEOMETRY_ID],
            },
        };
        let mut ctx = ffi::RTCIntersectContext::new();
        // SAFETY: `scene` is committed; `ctx` and `rh` are valid for the call.
        unsafe { ffi::rtcIntersect1(self.scene, &mut ctx, &mut rh) };
        (rh.hit.geomID != ffi::RTC_INVALID_GEOMETRY_ID).then_some((rh.ray.tfar, rh.hit.primID))
    }

    /// `rtcIntersect16` on `active`'s lanes of `p` (hits written into it).
    #[inline]
    fn trace_packet(&self, p: &mut Packet, active: u32) {
        let v = valid(active);
        let mut ctx = ffi::RTCIntersectContext::new();
        // SAFETY: `scene` is committed; `v` and `p.rh` are 64-byte aligned (their types'
        // `align(64)`) and valid for the call.
        unsafe { ffi::rtcIntersect16(v.0.as_ptr(), self.scene, &mut ctx, &mut p.rh) };
    }

    /// Closest hit: the triangle Embree finds, its distance and barycentrics re-measured
    /// with ptlab's shared triangle arithmetic (module doc), so that they have the bits
    /// `wide` reports for that triangle; where that test calls the ray a miss (a grazing
    /// hit Embree's robust test keeps), Embree's own `t` and the shared formula's
    /// barycentrics of the plane crossing.
    #[inline]
    pub fn closest(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> Option<(f32, u32, [f32; 2])> {
        let (t, id) = self.closest_embree(o, d, tmax)?;
        Some(self.remeasure(o, d, t, id))
    }

    /// Embree's hit `(t, id)` re-measured with the shared test ([`EmbreeAccel::closest`]).
    #[inline(always)]
    fn remeasure(&self, o: [f32; 3], d: [f32; 3], t: f32, id: u32) -> (f32, u32, [f32; 2]) {
        let v = &self.vertices[9 * id as usize..9 * id as usize + 9];
        let tri = Tri::new([v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]);
        match tri.hit(o, d, f32::INFINITY) {
            Some((t, uv)) => (t, id, uv),
            None => (t, id, tri.barycentrics(o, d)),
        }
    }

    /// [`EmbreeAccel::closest`] of `active`'s lanes of `p` in one `rtcIntersect16` (or lane
    /// by lane where the device has no 16-ray packets): lane `i` of the result is
    /// `closest` of lane `i`'s ray, bit for bit (module doc, "Packets").
    #[inline]
    pub fn closest_packet(
        &self,
        p: &mut Packet,
        active: u32,
    ) -> [Option<(f32, u32, [f32; 2])>; LANES] {
        let mut out = [None; LANES];
        if !self.ray16 {
            for (i, o) in out.iter_mut().enumerate() {
                if active >> i & 1 != 0 {
                    let tmax = p.rh.ray.tfar[i];
                    *o = self.closest(p.origin(i), p.direction(i), tmax);
                }
            }
            return out;
        }
        self.trace_packet(p, active);
        let mut m = active;
        while m != 0 {
            let i = m.trailing_zeros() as usize;
            m &= m - 1;
            if p.rh.hit.geomID[i] != ffi::RTC_INVALID_GEOMETRY_ID {
                let (t, id) = (p.rh.ray.tfar[i], p.rh.hit.primID[i]);
                out[i] = Some(self.remeasure(p.origin(i), p.direction(i), t, id));
            }
        }
        out
    }

    /// Whether any triangle is hit with `0 ≤ t ≤ tmax` (a one-lane packet where the device
    /// has 16-ray packets, as [`EmbreeAccel::closest_embree`]).
    #[inline]
    pub fn occluded(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> bool {
        if self.ray16 {
            let mut p = Packet::new();
            p.set(0, o, d, tmax);
            return self.occluded_packet(&mut p, 1) & 1 != 0;
        }
        let mut ray = Self::ray(o, d, tmax);
        let mut ctx = ffi::RTCIntersectContext::new();
        // SAFETY: as in `closest_embree1`; Embree sets `tfar` to −∞ on a hit.
        unsafe { ffi::rtcOccluded1(self.scene, &mut ctx, &mut ray) };
        ray.tfar == f32::NEG_INFINITY
    }

    /// Occlusion of `active`'s lanes of `p` in one `rtcOccluded16` (or lane by lane): bit
    /// `i` set where lane `i` is blocked, [`EmbreeAccel::occluded`] of its ray.
    #[inline]
    pub fn occluded_packet(&self, p: &mut Packet, active: u32) -> u32 {
        if !self.ray16 {
            let mut blocked = 0;
            for i in 0..LANES {
                if active >> i & 1 != 0 {
                    let tmax = p.rh.ray.tfar[i];
                    blocked |= u32::from(self.occluded(p.origin(i), p.direction(i), tmax)) << i;
                }
            }
            return blocked;
        }
        let v = valid(active);
        let mut ctx = ffi::RTCIntersectContext::new();
        // SAFETY: as in `trace_packet`; Embree sets an occluded lane's `tfar` to −∞.
        unsafe { ffi::rtcOccluded16(v.0.as_ptr(), self.scene, &mut ctx, &mut p.rh.ray) };
        let mut blocked = 0;
        for i in 0..LANES {
            blocked |= u32::from(p.rh.ray.tfar[i] == f32::NEG_INFINITY) << i;
        }
        blocked & active
    }
}

impl Drop for EmbreeAccel {
    fn drop(&mut self) {
        // SAFETY: the handles were created in `build` and are released once, scene first
        // (it holds the geometry, which reads the buffers dropped after this).
        unsafe {
            if !self.scene.is_null() {
                ffi::rtcReleaseScene(self.scene);
            }
            ffi::rtcReleaseDevice(self.device);
        }
    }
}

fn error_name(code: ffi::RTCError) -> &'static str {
    match code {
        0 => "RTC_ERROR_NONE",
        1 => "RTC_ERROR_UNKNOWN",
        2 => "RTC_ERROR_INVALID_ARGUMENT",
        3 => "RTC_ERROR_INVALID_OPERATION",
        4 => "RTC_ERROR_OUT_OF_MEMORY",
        5 => "RTC_ERROR_UNSUPPORTED_CPU",
        6 => "RTC_ERROR_CANCELLED",
        _ => "unknown Embree error",
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3A;
    use rand::{RngExt, SeedableRng, rngs::SmallRng};

    /// A height-field grid (shared edges and vertices between non-coplanar neighbours) and
    /// rays from above aimed at its vertices and edge points, in runs from one origin.
    /// A ray: origin, direction, `tmax`.
    type TestRay = ([f32; 3], [f32; 3], f32);

    fn grid_and_rays(rng: &mut SmallRng) -> (Vec<Triangle>, Vec<TestRay>) {
        let n = 40;
        let h = |i: usize, j: usize| {
            let (x, y) = (i as f32 / n as f32, j as f32 / n as f32);
            Vec3A::new(x, y, 0.1 * (7.0 * x).sin() * (5.0 * y).cos())
        };
        let mut tris = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let (a, b, c, d) = (h(i, j), h(i + 1, j), h(i + 1, j + 1), h(i, j + 1));
                for (v0, v1, v2) in [(a, b, c), (a, c, d)] {
                    tris.push(Triangle { v0, v1, v2 });
                }
            }
        }
        let mut rays = Vec::new();
        while rays.len() < 40_000 {
            let o = Vec3A::new(rng.random(), rng.random(), 1.0 + rng.random::<f32>());
            let first = rng.random_range(0..tris.len());
            for k in 0..16 {
                let t = &tris[(first + k) % tris.len()];
                let (a, b) = if k % 2 == 0 {
                    (t.v0, t.v1)
                } else {
                    (t.v1, t.v2)
                };
                let target = match k % 3 {
                    0 => a,
                    1 => (a + b) * 0.5,
                    _ => a + (b - a) * rng.random::<f32>(),
                };
                let d = (target - o).normalize();
                rays.push((o.into(), d.into(), f32::INFINITY));
            }
        }
        (tris, rays)
    }

    /// Where the device has 16-ray packets: a ray's lane in a full `rtcIntersect16` /
    /// `rtcOccluded16` packet gives what the one-lane packet (`closest_embree`, what
    /// `Accel::intersect` runs) gives, and what `rtcIntersect1` gives, bit for bit, on rays
    /// through shared edges and vertices (so the ray1 fallback renders the same images).
    #[test]
    fn packet_lanes_equal_single_rays() {
        let mut rng = SmallRng::seed_from_u64(16);
        let (tris, rays) = grid_and_rays(&mut rng);
        let (e, _) = EmbreeAccel::build(&tris).unwrap();
        if !e.packets() {
            eprintln!("no native 16-ray packets on this device: skipped");
            return;
        }
        let bits = |h: Option<(f32, u32)>| h.map(|(t, id)| (t.to_bits(), id));
        let mut hits = 0;
        for chunk in rays.chunks(LANES) {
            let mut p = Packet::new();
            for (i, &(o, d, tmax)) in chunk.iter().enumerate() {
                p.set(i, o, d, tmax);
            }
            let active = (1u32 << chunk.len()) - 1;
            let mut q = Packet::new();
            q.rh = p.rh;
            let blocked = e.occluded_packet(&mut q, active);
            e.trace_packet(&mut p, active);
            for (i, &(o, d, tmax)) in chunk.iter().enumerate() {
                let lane = (p.rh.hit.geomID[i] != ffi::RTC_INVALID_GEOMETRY_ID)
                    .then_some((p.rh.ray.tfar[i], p.rh.hit.primID[i]));
                assert_eq!(
                    bits(lane),
                    bits(e.closest_embree(o, d, tmax)),
                    "{o:?} {d:?}"
                );
                assert_eq!(
                    bits(lane),
                    bits(e.closest_embree1(o, d, tmax)),
                    "{o:?} {d:?}"
                );
                assert_eq!(blocked >> i & 1 != 0, e.occluded(o, d, tmax));
                hits += usize::from(lane.is_some());
            }
        }
        assert!(hits > rays.len() / 2, "{hits} hits");
    }
}
