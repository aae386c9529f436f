//! `embree`: Intel Embree 3 (Wald et al. 2014, "Embree: A Kernel Framework for Efficient
//! CPU Ray Tracing") — the CPU traversal Mitsuba 3, Cycles and OSPRay use, and so the rate
//! ptlab's own `wide` BVH is measured against. Behind the cargo feature `embree` (links
//! Debian's `libembree3`, installed by `scripts/setup-embree`).
//!
//! One triangle geometry over shared buffers (the scene's triangles in input order, so
//! Embree's `primID` is the global triangle index), built at Embree's default (medium)
//! quality with `RTC_SCENE_FLAG_ROBUST` (Embree's watertight-leaning triangle test, so a
//! ray through a shared edge is not lost between its two triangles), and queried one ray
//! at a time with `rtcIntersect1` / `rtcOccluded1`. Analytic spheres stay outside Embree,
//! in [`super::Accel`]'s own sphere test, as for the other backends.
//!
//! Embree's triangle test is its own Möller–Trumbore variant, so its `t` differs from the
//! other backends' in the last bits. [`EmbreeAccel::closest`] therefore re-measures the
//! triangle Embree found with ptlab's shared arithmetic ([`super::wide::triangle::Tri`],
//! obvhs' `RtTriangle` term for term): where `embree` and `wide` pick the same triangle they
//! report the same bits, and images differ between them only where they pick different
//! triangles (rays through edges). [`EmbreeAccel::closest_embree`] is Embree alone (the
//! raw rate the `rays` experiment measures).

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
            let version = rtcGetDeviceProperty(device, 0);
            let scene = ffi::rtcNewScene(device);
            let accel = EmbreeAccel {
                device,
                scene,
                vertices,
                indices,
                memory,
                version,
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

    /// Embree's closest hit with `0 ≤ t ≤ tmax`, as Embree measures it: `(t, triangle)`.
    #[inline]
    pub fn closest_embree(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> Option<(f32, u32)> {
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

    /// Closest hit: the triangle Embree finds, its distance and barycentrics re-measured
    /// with ptlab's shared triangle arithmetic (module doc), so that they have the bits
    /// `wide` reports for that triangle; where that test calls the ray a miss (a grazing
    /// hit Embree's robust test keeps), Embree's own `t` and the shared formula's
    /// barycentrics of the plane crossing.
    #[inline]
    pub fn closest(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> Option<(f32, u32, [f32; 2])> {
        let (t, id) = self.closest_embree(o, d, tmax)?;
        let v = &self.vertices[9 * id as usize..9 * id as usize + 9];
        let tri = Tri::new([v[0], v[1], v[2]], [v[3], v[4], v[5]], [v[6], v[7], v[8]]);
        Some(match tri.hit(o, d, f32::INFINITY) {
            Some((t, uv)) => (t, id, uv),
            None => (t, id, tri.barycentrics(o, d)),
        })
    }

    /// Whether any triangle is hit with `0 ≤ t ≤ tmax`.
    #[inline]
    pub fn occluded(&self, o: [f32; 3], d: [f32; 3], tmax: f32) -> bool {
        let mut ray = Self::ray(o, d, tmax);
        let mut ctx = ffi::RTCIntersectContext::new();
        // SAFETY: as in `closest_embree`; Embree sets `tfar` to −∞ on a hit.
        unsafe { ffi::rtcOccluded1(self.scene, &mut ctx, &mut ray) };
        ray.tfar == f32::NEG_INFINITY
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
