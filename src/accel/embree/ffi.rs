//! The part of Embree 3's C API (`embree3/rtcore*.h`, 3.13.5 as Debian bookworm ships it)
//! that the `embree` backend calls, declared by hand: a dozen functions, four enums' worth
//! of constants and the single-ray and 16-ray structs, so the feature needs no bindgen/libclang step at build
//! time. Every declaration mirrors the header line it names; the struct layouts are
//! checked by size and alignment below (`RTC_MAX_INSTANCE_LEVEL_COUNT` is 1 and
//! `RTC_MIN_WIDTH` 0 in that build's `rtcore_config.h`).

#![allow(non_camel_case_types, non_snake_case, dead_code)]

use std::ffi::{c_char, c_uint, c_void};

pub type RTCDevice = *mut c_void;
pub type RTCScene = *mut c_void;
pub type RTCGeometry = *mut c_void;

/// `enum RTCError` (rtcore_device.h).
pub type RTCError = c_uint;
pub const RTC_ERROR_NONE: RTCError = 0;

/// `RTC_FORMAT_UINT3` = `RTC_FORMAT_UINT` (0x5001) + 2; `RTC_FORMAT_FLOAT3` = 0x9001 + 2
/// (rtcore_common.h, `enum RTCFormat`).
pub const RTC_FORMAT_UINT3: c_uint = 0x5003;
pub const RTC_FORMAT_FLOAT3: c_uint = 0x9003;
/// `enum RTCBufferType` (rtcore_buffer.h).
pub const RTC_BUFFER_TYPE_INDEX: c_uint = 0;
pub const RTC_BUFFER_TYPE_VERTEX: c_uint = 1;
/// `enum RTCGeometryType` (rtcore_geometry.h).
pub const RTC_GEOMETRY_TYPE_TRIANGLE: c_uint = 0;
/// `enum RTCBuildQuality` (rtcore_common.h).
pub const RTC_BUILD_QUALITY_MEDIUM: c_uint = 1;
pub const RTC_BUILD_QUALITY_HIGH: c_uint = 2;
/// `enum RTCSceneFlags` (rtcore_scene.h).
pub const RTC_SCENE_FLAG_ROBUST: c_uint = 1 << 2;
/// `enum RTCIntersectContextFlags`.
pub const RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT: c_uint = 0;
pub const RTC_INTERSECT_CONTEXT_FLAG_COHERENT: c_uint = 1;
/// `enum RTCDeviceProperty` (rtcore_device.h).
pub const RTC_DEVICE_PROPERTY_VERSION: c_uint = 0;
pub const RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED: c_uint = 34;
/// `RTC_INVALID_GEOMETRY_ID` (`(unsigned int)-1`).
pub const RTC_INVALID_GEOMETRY_ID: c_uint = u32::MAX;

/// `struct RTC_ALIGN(16) RTCRay` (rtcore_ray.h).
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug)]
pub struct RTCRay {
    pub org_x: f32,
    pub org_y: f32,
    pub org_z: f32,
    pub tnear: f32,
    pub dir_x: f32,
    pub dir_y: f32,
    pub dir_z: f32,
    pub time: f32,
    pub tfar: f32,
    pub mask: c_uint,
    pub id: c_uint,
    pub flags: c_uint,
}

/// `struct RTC_ALIGN(16) RTCHit` (rtcore_ray.h), one instance level.
#[repr(C, align(16))]
#[derive(Clone, Copy, Debug)]
pub struct RTCHit {
    pub Ng_x: f32,
    pub Ng_y: f32,
    pub Ng_z: f32,
    pub u: f32,
    pub v: f32,
    pub primID: c_uint,
    pub geomID: c_uint,
    pub instID: [c_uint; 1],
}

/// `struct RTCRayHit` (rtcore_ray.h).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RTCRayHit {
    pub ray: RTCRay,
    pub hit: RTCHit,
}

/// `struct RTC_ALIGN(64) RTCRay16` (rtcore_ray.h): [`RTCRay`]'s fields, one 16-lane array
/// each (SoA).
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct RTCRay16 {
    pub org_x: [f32; 16],
    pub org_y: [f32; 16],
    pub org_z: [f32; 16],
    pub tnear: [f32; 16],
    pub dir_x: [f32; 16],
    pub dir_y: [f32; 16],
    pub dir_z: [f32; 16],
    pub time: [f32; 16],
    pub tfar: [f32; 16],
    pub mask: [c_uint; 16],
    pub id: [c_uint; 16],
    pub flags: [c_uint; 16],
}

/// `struct RTC_ALIGN(64) RTCHit16` (rtcore_ray.h), one instance level
/// (`instID[RTC_MAX_INSTANCE_LEVEL_COUNT][16]`).
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct RTCHit16 {
    pub Ng_x: [f32; 16],
    pub Ng_y: [f32; 16],
    pub Ng_z: [f32; 16],
    pub u: [f32; 16],
    pub v: [f32; 16],
    pub primID: [c_uint; 16],
    pub geomID: [c_uint; 16],
    pub instID: [[c_uint; 16]; 1],
}

/// `struct RTCRayHit16` (rtcore_ray.h).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RTCRayHit16 {
    pub ray: RTCRay16,
    pub hit: RTCHit16,
}

/// The `valid` argument of `rtcIntersect16` / `rtcOccluded16`: −1 for an active lane, 0 for
/// an inactive one. Embree 3.13 rejects a mask not aligned to 64 bytes
/// (`RTC_ERROR_INVALID_ARGUMENT`, api/rtcore.cpp), hence the wrapper.
#[repr(C, align(64))]
#[derive(Clone, Copy, Debug)]
pub struct Valid16(pub [i32; 16]);

/// `struct RTCIntersectContext` (rtcore_common.h) with one instance level and no
/// `minWidthDistanceFactor`; [`RTCIntersectContext::new`] is `rtcInitIntersectContext`
/// (a header inline, so not in the library).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RTCIntersectContext {
    pub flags: c_uint,
    pub filter: Option<unsafe extern "C" fn(*const c_void)>,
    pub instID: [c_uint; 1],
}

impl RTCIntersectContext {
    pub fn new() -> RTCIntersectContext {
        RTCIntersectContext {
            flags: RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT,
            filter: None,
            instID: [RTC_INVALID_GEOMETRY_ID],
        }
    }
}

// The layouts the C compiler gives these structs on x86-64 (and aarch64) Linux.
const _: () = assert!(size_of::<RTCRay>() == 48 && align_of::<RTCRay>() == 16);
const _: () = assert!(size_of::<RTCHit>() == 32 && align_of::<RTCHit>() == 16);
const _: () = assert!(size_of::<RTCRayHit>() == 80);
const _: () = assert!(size_of::<RTCIntersectContext>() == 24);
const _: () = assert!(size_of::<RTCRay16>() == 12 * 64 && align_of::<RTCRay16>() == 64);
const _: () = assert!(size_of::<RTCHit16>() == 8 * 64 && align_of::<RTCHit16>() == 64);
const _: () = assert!(size_of::<RTCRayHit16>() == 20 * 64 && align_of::<RTCRayHit16>() == 64);
const _: () = assert!(size_of::<Valid16>() == 64 && align_of::<Valid16>() == 64);
// Field offsets the C compiler gives (each field is a 64-byte array, in header order).
const _: () = assert!(std::mem::offset_of!(RTCRay16, tnear) == 3 * 64);
const _: () = assert!(std::mem::offset_of!(RTCRay16, tfar) == 8 * 64);
const _: () = assert!(std::mem::offset_of!(RTCRay16, flags) == 11 * 64);
const _: () = assert!(std::mem::offset_of!(RTCHit16, primID) == 5 * 64);
const _: () = assert!(std::mem::offset_of!(RTCHit16, geomID) == 6 * 64);
const _: () = assert!(std::mem::offset_of!(RTCHit16, instID) == 7 * 64);
const _: () = assert!(std::mem::offset_of!(RTCRayHit16, hit) == 12 * 64);

#[link(name = "embree3")]
unsafe extern "C" {
    /// rtcore_device.h
    pub fn rtcNewDevice(config: *const c_char) -> RTCDevice;
    pub fn rtcReleaseDevice(device: RTCDevice);
    pub fn rtcGetDeviceError(device: RTCDevice) -> RTCError;
    /// rtcore_scene.h
    pub fn rtcNewScene(device: RTCDevice) -> RTCScene;
    pub fn rtcReleaseScene(scene: RTCScene);
    pub fn rtcAttachGeometry(scene: RTCScene, geometry: RTCGeometry) -> c_uint;
    pub fn rtcCommitScene(scene: RTCScene);
    pub fn rtcSetSceneBuildQuality(scene: RTCScene, quality: c_uint);
    pub fn rtcSetSceneFlags(scene: RTCScene, flags: c_uint);
    pub fn rtcIntersect1(
        scene: RTCScene,
        context: *mut RTCIntersectContext,
        rayhit: *mut RTCRayHit,
    );
    pub fn rtcOccluded1(scene: RTCScene, context: *mut RTCIntersectContext, ray: *mut RTCRay);
    pub fn rtcIntersect16(
        valid: *const i32,
        scene: RTCScene,
        context: *mut RTCIntersectContext,
        rayhit: *mut RTCRayHit16,
    );
    pub fn rtcOccluded16(
        valid: *const i32,
        scene: RTCScene,
        context: *mut RTCIntersectContext,
        ray: *mut RTCRay16,
    );
    /// rtcore_geometry.h
    pub fn rtcNewGeometry(device: RTCDevice, kind: c_uint) -> RTCGeometry;
    pub fn rtcReleaseGeometry(geometry: RTCGeometry);
    pub fn rtcCommitGeometry(geometry: RTCGeometry);
    pub fn rtcSetGeometryBuildQuality(geometry: RTCGeometry, quality: c_uint);
    pub fn rtcSetSharedGeometryBuffer(
        geometry: RTCGeometry,
        kind: c_uint,
        slot: c_uint,
        format: c_uint,
        ptr: *const c_void,
        byte_offset: usize,
        byte_stride: usize,
        item_count: usize,
    );
}
