//! Instantiation of the parsed Mitsuba objects: each supported plugin reads its parameters
//! with Mitsuba 3's names and defaults (cited per plugin below) and everything else is an
//! error naming the plugin or parameter and its file and line.
//!
//! Supported: shapes `obj ply serialized rectangle cube disk sphere cylinder shapegroup
//! instance`;
//! BSDFs `diffuse conductor roughconductor dielectric thindielectric roughdielectric
//! twosided plastic roughplastic mask` and (in `plugins/bsdfs.rs`) `bumpmap normalmap
//! blendbsdf pplastic`; textures `bitmap checkerboard
//! mesh_attribute`; emitters `area point spot projector
//! directional constant envmap`; sensors `perspective thinlens` and (in
//! `plugins/sensors.rs`) `orthographic`, with film `hdrfilm`, rfilters `box tent gaussian`
//! and samplers `independent stratified multijitter orthogonal ldsampler` (nested or a
//! top-level `<sampler id>` used by `<ref>`; the default of `ptlab render` unless
//! `--sampler` is given); integrators `path` and (in `plugins/integrators.rs`) `direct` and `aov`.

use super::camera::{self, Camera, FovAxis, ThinLens};
use super::mitsuba::hash_chunk;
use super::props::{Class, Graph, Prop, Props, Value, suggestion};
use super::{
    FilmDesc, Filter, Fnv1a, INSTANCE_PREFIX, IntegratorDesc, Mesh, SceneDesc, Sphere, shapes,
    transform,
};
use crate::bsdf::named_conductors::NAMED_CONDUCTORS;
use crate::bsdf::plastic::Plastic;
use crate::bsdf::roughplastic::RoughPlastic;
use crate::bsdf::{Bsdf, MicrofacetKind, ior};
use crate::emitter::{AreaShape, Emitter, Envmap};
use crate::math::{Mat4, Rgb, Vec3};
use crate::texture::{BitmapOptions, TexFilter, Texture, WrapMode};
use glam::DMat4;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

mod bsdfs;
mod integrators;
mod sensors;

struct SensorDesc {
    camera: Camera,
    film: FilmDesc,
    spp: u32,
    sampler: String,
    sampler_params: super::SceneSamplerParams,
}

struct Builder<'g> {
    g: &'g Graph,
    /// Folders to resolve relative file names against, in order.
    search: Vec<PathBuf>,
    hash: &'g mut Fnv1a,
    bsdf_index: HashMap<usize, u32>,
    textures: HashMap<usize, Texture>,
    /// Shapes and emitters already instantiated (each may exist once).
    instantiated: HashSet<usize>,
    default_bsdf: [Option<u32>; 2],
    sensor: Option<SensorDesc>,
    integrator: Option<IntegratorDesc>,
    has_environment: bool,
    meshes: Vec<Mesh>,
    spheres: Vec<Sphere>,
    cylinders: Vec<super::Cylinder>,
    /// Mesh-attribute names the scene's `mesh_attribute` textures read (their slots).
    attribute_names: Vec<String>,
    /// Every attribute name a `mesh_attribute` texture was requested with, in order (a
    /// BSDF's are the ones pushed while it was built).
    attr_uses: Vec<String>,
    /// BSDF index → the attribute names its textures read.
    bsdf_attrs: HashMap<u32, Vec<String>>,
    bsdfs: Vec<Bsdf>,
    emitters: Vec<Emitter>,
    warnings: Vec<String>,
}

/// Builds the scene description from the object graph.
pub(crate) fn build(g: &Graph, search: Vec<PathBuf>, hash: &mut Fnv1a) -> crate::Result<SceneDesc> {
    let mut b = Builder {
        g,
        search,
        hash,
        bsdf_index: HashMap::new(),
        textures: HashMap::new(),
        instantiated: HashSet::new(),
        default_bsdf: [None, None],
        sensor: None,
        integrator: None,
        has_environment: false,
        meshes: Vec::new(),
        spheres: Vec::new(),
        cylinders: Vec::new(),
        attribute_names: Vec::new(),
        attr_uses: Vec::new(),
        bsdf_attrs: HashMap::new(),
        bsdfs: Vec::new(),
        emitters: Vec::new(),
        warnings: Vec::new(),
    };
    let root = &g.objs[g.root];
    let p = Props::new(root);
    for prop in p.objects() {
        p.consume(prop);
        let idx = g.resolve(prop)?.expect("objects() yields objects");
        let obj = &g.objs[idx];
        match obj.class {
            Class::Sensor => b.sensor(idx)?,
            Class::Integrator => {
                if b.integrator.is_some() {
                    return Err(obj
                        .loc
                        .err("only one <integrator> can be specified per scene"));
                }
                b.integrator = Some(b.integrator(idx)?); // plugins/integrators.rs
            }
            // Mitsuba adds surface emitters through their shape only; a top-level `area`
            // emitter that no shape references has no effect there either.
            Class::Emitter if obj.ty == "area" => {}
            Class::Emitter => {
                let e = b.emitter(idx)?;
                b.emitters.push(e);
            }
            Class::Shape if obj.ty == "shapegroup" => b.shapegroup(idx).map(|_| ())?,
            Class::Shape if obj.ty == "instance" => b.instance(idx)?,
            Class::Shape => b.shape(idx)?,
            Class::Bsdf | Class::Texture => {
                let built = if obj.class == Class::Bsdf {
                    b.bsdf_index(idx).map(|_| ())
                } else {
                    b.texture(idx).map(|_| ())
                };
                match built {
                    // A top-level material or texture that nothing references cannot
                    // change the image: a plugin ptlab lacks inside it is a warning (as
                    // exporters such as Blender's write unused materials), not an error.
                    Err(crate::Error::Parse { file, line, msg })
                        if is_unsupported_plugin(&msg) && !referenced(g, idx) =>
                    {
                        b.warnings.push(format!(
                            "{}:{}: {}{} is not referenced by anything and was skipped: {}:{line}: {msg}",
                            obj.loc.file.display(),
                            obj.loc.line,
                            obj.what(),
                            obj.id.as_ref().map(|i| format!(" (id \"{i}\")")).unwrap_or_default(),
                            file.display(),
                        ));
                    }
                    r => r?,
                }
            }
            // Mitsuba instantiates a top-level `<sampler id=…>` (sensors use it through
            // `<ref>`) and the scene ignores it; check its parameters all the same.
            Class::Sampler => {
                b.sampler(idx)?;
            }
            Class::Film | Class::RFilter => {
                let inside = if obj.class == Class::RFilter {
                    "<film>"
                } else {
                    "<sensor>"
                };
                return Err(obj
                    .loc
                    .err(format!("{} must be nested inside a {inside}", obj.what())));
            }
            Class::Scene => return Err(obj.loc.err("<scene> cannot be nested")),
        }
    }
    p.finish(g)?;
    let Some(sensor) = b.sensor else {
        return Err(root.loc.err(
            "the scene has no <sensor>: Mitsuba then places a default camera from the scene's \
             bounding box, which ptlab does not reproduce; add a perspective or thinlens sensor",
        ));
    };
    Ok(SceneDesc {
        source: None,
        content_hash: b.hash.finish(),
        camera: sensor.camera,
        film: sensor.film,
        integrator: b.integrator.unwrap_or_default(),
        spp: sensor.spp,
        sampler: sensor.sampler,
        sampler_params: sensor.sampler_params,
        warnings: b.warnings,
        meshes: b.meshes,
        spheres: b.spheres,
        cylinders: b.cylinders,
        attribute_names: b.attribute_names,
        bsdfs: b.bsdfs,
        emitters: b.emitters,
    })
}

/// Whether an error message is [`unsupported`]'s.
fn is_unsupported_plugin(msg: &str) -> bool {
    msg.starts_with("unsupported ") && msg.contains(" plugin \"")
}

/// Whether any `<ref>` in the graph names object `idx` (by its id or an alias of it).
fn referenced(g: &Graph, idx: usize) -> bool {
    g.objs.iter().any(|o| {
        o.props
            .iter()
            .any(|p| matches!(&p.value, Value::Ref(r) if g.ids.get(r) == Some(&idx)))
    })
}

fn unsupported(p: &Props, class: &str, supported: &str) -> crate::Error {
    let hint = suggestion(&p.obj.ty, supported.split(", "));
    p.obj.loc.err(format!(
        "unsupported {class} plugin \"{}\"{hint} (ptlab supports {supported})",
        p.obj.ty
    ))
}

fn f32_of(v: f64) -> f32 {
    v as f32
}

impl Builder<'_> {
    /// Resolves a file parameter like Mitsuba's file resolver, reads it and adds it to the
    /// content hash.
    fn read_file(
        &mut self,
        p: &Props,
        prop: &Prop,
        rel: &str,
    ) -> crate::Result<(PathBuf, Vec<u8>)> {
        let rel_path = Path::new(rel);
        let candidates: Vec<PathBuf> = if rel_path.is_absolute() {
            vec![rel_path.to_path_buf()]
        } else {
            self.search.iter().map(|d| d.join(rel_path)).collect()
        };
        let Some(path) = candidates.iter().find(|c| c.is_file()).cloned() else {
            return Err(p.err_at(
                prop,
                format!(
                    "file \"{rel}\" not found (looked for {})",
                    candidates
                        .iter()
                        .map(|c| format!("\"{}\"", c.display()))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        };
        let bytes = std::fs::read(&path)
            .map_err(|e| p.err_at(prop, format!("cannot read \"{}\": {e}", path.display())))?;
        hash_chunk(self.hash, &bytes);
        Ok((path, bytes))
    }

    fn filename(&mut self, p: &Props) -> crate::Result<(PathBuf, Vec<u8>)> {
        let Some((name, prop)) = p.string("filename")? else {
            return Err(p.err("the parameter \"filename\" is required"));
        };
        self.read_file(p, prop, name)
    }

    /// The object a nested/ref property designates, which must be of `class`.
    fn child_of_class(&self, p: &Props, prop: &Prop, class: Class) -> crate::Result<usize> {
        let idx = self.g.resolve(prop)?.expect("object property");
        let obj = &self.g.objs[idx];
        if obj.class != class {
            return Err(p.err_at(
                prop,
                format!(
                    "parameter \"{}\" must be a <{}>, but {} was given",
                    prop.name,
                    class.tag(),
                    obj.what()
                ),
            ));
        }
        Ok(idx)
    }

    /// A spectrum-or-texture parameter (Mitsuba's `props.texture<Texture>(name, default)`):
    /// `<rgb>`, a constant `<spectrum>`, a `<float>` or a nested/referenced `<texture>`.
    fn texture_param(
        &mut self,
        p: &Props,
        name: &'static str,
        default: f32,
    ) -> crate::Result<Texture> {
        let Some(prop) = p.get(name) else {
            return Ok(Texture::Constant(Rgb::splat(default)));
        };
        Ok(match &prop.value {
            Value::Rgb(c) => Texture::Constant(c.as_vec3()),
            Value::Spectrum(v) | Value::Float(v) => Texture::Constant(Rgb::splat(*v as f32)),
            Value::Int(v) => Texture::Constant(Rgb::splat(*v as f32)),
            Value::Object(_) | Value::Ref(_) => {
                let idx = self.child_of_class(p, prop, Class::Texture)?;
                self.texture(idx)?
            }
            other => {
                return Err(p.err_at(
                    prop,
                    format!(
                        "parameter \"{name}\" must be an <rgb>, <spectrum>, <float> or <texture>, but a {} was given",
                        other.type_name()
                    ),
                ));
            }
        })
    }

    /// A parameter that ptlab needs as one constant colour.
    fn color_param(&mut self, p: &Props, name: &'static str, default: f32) -> crate::Result<Rgb> {
        if let Some(prop) = p.obj.props.iter().find(|q| q.name == name) {
            if matches!(prop.value, Value::Object(_) | Value::Ref(_)) {
                p.get(name);
                return Err(p.err_at(
                    prop,
                    format!(
                        "parameter \"{name}\" must be a constant colour (<rgb>, constant <spectrum> or <float>); textures are not supported here"
                    ),
                ));
            }
        }
        match self.texture_param(p, name, default)? {
            Texture::Constant(c) => Ok(c),
            _ => unreachable!("non-object values are constants"),
        }
    }

    fn to_world(p: &Props) -> crate::Result<Mat4> {
        Ok(transform::to_f32(
            &p.transform("to_world")?.unwrap_or(DMat4::IDENTITY),
        ))
    }

    fn once(&mut self, idx: usize) -> crate::Result<()> {
        if !self.instantiated.insert(idx) {
            let obj = &self.g.objs[idx];
            return Err(obj.loc.err(format!(
                "{} (id \"{}\") is used more than once; Mitsuba attaches a shape or emitter to one place only",
                obj.what(),
                obj.id.as_deref().unwrap_or("")
            )));
        }
        Ok(())
    }

    // ---------------------------------------------------------------- shapes

    /// A shape (`src/shapes/*.cpp` with the `Shape`/`Mesh` base classes): `to_world`,
    /// `flip_normals`, one nested BSDF (default: `diffuse` with reflectance 0.5, or 0 when
    /// the shape emits — `Shape::Shape` in `src/render/shape.cpp`) and at most one `area`
    /// emitter.
    fn shape(&mut self, idx: usize) -> crate::Result<()> {
        self.once(idx)?;
        self.shape_in(idx, None)
    }

    /// [`Builder::shape`] placed by an instance: `parent` is the instance's `to_world`
    /// (applied after the shape's own) and its name, for the mesh name.
    fn shape_in(&mut self, idx: usize, parent: Option<(&DMat4, &str)>) -> crate::Result<()> {
        let g = self.g;
        let obj = &g.objs[idx];
        let p = Props::new(obj);
        let mut bsdf = None;
        let mut emitter = None;
        for prop in p.objects() {
            let c = g.resolve(prop)?.expect("object property");
            match g.objs[c].class {
                Class::Bsdf => {
                    if bsdf.replace(c).is_some() {
                        return Err(p.err_at(prop, "only a single BSDF can be specified per shape"));
                    }
                    p.consume(prop);
                }
                Class::Emitter => {
                    if emitter.replace(c).is_some() {
                        return Err(
                            p.err_at(prop, "only a single emitter can be specified per shape")
                        );
                    }
                    p.consume(prop);
                }
                _ => {}
            }
        }
        let own = p.transform("to_world")?.unwrap_or(DMat4::IDENTITY);
        let to_world = transform::to_f32(&match parent {
            Some((m, _)) => *m * own,
            None => own,
        });
        let flip_normals = p.bool_or("flip_normals", false)?;
        enum Geo {
            File {
                obj: bool,
                face_normals: bool,
                flip_tex: bool,
            },
            Serialized {
                face_normals: bool,
                shape_index: u32,
            },
            Rectangle,
            Disk,
            Cube {
                face_normals: bool,
            },
            Sphere {
                center: Vec3,
                radius: f32,
            },
            Cylinder {
                p0: Vec3,
                p1: Vec3,
                radius: f32,
            },
        }
        let geo = match obj.ty.as_str() {
            "obj" => Geo::File {
                obj: true,
                face_normals: p.bool_or("face_normals", false)?,
                flip_tex: p.bool_or("flip_tex_coords", true)?,
            },
            "ply" => Geo::File {
                obj: false,
                face_normals: p.bool_or("face_normals", false)?,
                flip_tex: false,
            },
            // `src/shapes/serialized.cpp`: `shape_index` 0, `face_normals` false.
            "serialized" => Geo::Serialized {
                face_normals: p.bool_or("face_normals", false)?,
                shape_index: {
                    let i = p.int_or("shape_index", 0)?;
                    u32::try_from(i)
                        .map_err(|_| p.err(format!("shape_index = {i} must be non-negative")))?
                },
            },
            "rectangle" => Geo::Rectangle,
            "disk" => Geo::Disk,
            "cube" => Geo::Cube {
                face_normals: p.bool_or("face_normals", false)?,
            },
            "sphere" => Geo::Sphere {
                center: p.point("center")?.unwrap_or_default().as_vec3(),
                radius: f32_of(p.float_or("radius", 1.0)?),
            },
            // `src/shapes/cylinder.cpp`: `p0` (0, 0, 0), `p1` (0, 0, 1), `radius` 1.
            "cylinder" => Geo::Cylinder {
                p0: p.point("p0")?.unwrap_or_default().as_vec3(),
                p1: p.point("p1")?.map_or(Vec3::Z, |v| v.as_vec3()),
                radius: f32_of(p.float_or("radius", 1.0)?),
            },
            _ => {
                return Err(unsupported(
                    &p,
                    "shape",
                    "obj, ply, serialized, rectangle, cube, disk, sphere, cylinder, shapegroup, instance",
                ));
            }
        };
        // File names are read before `finish` so that "filename" counts as used.
        let file = match geo {
            Geo::File { .. } | Geo::Serialized { .. } => Some(self.filename(&p)?),
            _ => None,
        };
        p.finish(g)?;

        let bsdf = match bsdf {
            Some(b) => self.bsdf_index(b)?,
            None => self.default_bsdf(emitter.is_some()),
        };
        let wrap = |e: String| p.err(e);
        let attr_names = self.bsdf_attrs.get(&bsdf).cloned().unwrap_or_default();
        if !attr_names.is_empty() && matches!(geo, Geo::Sphere { .. } | Geo::Cylinder { .. }) {
            return Err(p.err(format!(
                "the BSDF reads the mesh attribute \"{}\" (mesh_attribute), but a {} has no attributes",
                attr_names[0], obj.ty
            )));
        }
        if let Geo::Sphere { center, radius } = geo {
            let (center, radius, rotation, flip) =
                shapes::sphere(&to_world, center, radius).map_err(wrap)?;
            let emitter = match emitter {
                Some(e) => Some(self.area_emitter(e, AreaShape::Sphere { center, radius })?),
                None => None,
            };
            self.spheres.push(Sphere {
                center,
                radius,
                rotation,
                bsdf,
                emitter,
                flip_normals: flip_normals ^ flip,
            });
            return Ok(());
        }
        if let Geo::Cylinder { p0, p1, radius } = geo {
            let (to_world, radius, length) =
                shapes::cylinder(&to_world, p0, p1, radius).map_err(wrap)?;
            let emitter = match emitter {
                Some(e) => Some(self.area_emitter(
                    e,
                    AreaShape::Cylinder {
                        to_world,
                        radius,
                        length,
                        flip_normals,
                    },
                )?),
                None => None,
            };
            self.cylinders.push(super::Cylinder {
                to_world,
                radius,
                length,
                bsdf,
                emitter,
                flip_normals,
            });
            return Ok(());
        }
        let mut mesh = match geo {
            Geo::File {
                obj: is_obj,
                face_normals,
                flip_tex,
            } => {
                let (path, bytes) = file.expect("read above");
                let mut m = if is_obj {
                    super::obj::parse(&bytes, &path, flip_tex)
                } else {
                    super::ply::parse(&bytes, &path)
                }
                .map_err(|e| p.err(e))?;
                shapes::finish_mesh(&mut m, &to_world, face_normals)
                    .map_err(|e| p.err(format!("{}: {e}", path.display())))?;
                m.name = format!("{} {}", obj.ty, m.name);
                m
            }
            Geo::Serialized {
                face_normals,
                shape_index,
            } => {
                let (path, bytes) = file.expect("read above");
                let parsed =
                    super::serialized::parse(&bytes, &path, shape_index).map_err(|e| p.err(e))?;
                let mut m = parsed.mesh;
                // The file's face-normals flag (0x0010) is documented but not acted on by
                // Mitsuba 3.9.1 (`mi.load_dict` still yields vertex normals), so only the
                // `face_normals` parameter selects them, as there.
                let _ = parsed.face_normals;
                shapes::finish_mesh(&mut m, &to_world, face_normals)
                    .map_err(|e| p.err(format!("{}: {e}", path.display())))?;
                let file_name = path.file_name().unwrap_or_default().to_string_lossy();
                m.name = format!("serialized {file_name}@{shape_index} {}", m.name);
                m
            }
            Geo::Rectangle => shapes::rectangle(&to_world),
            Geo::Disk => shapes::disk(&to_world),
            Geo::Cube { face_normals } => {
                let mut m = shapes::cube(&to_world);
                if face_normals {
                    m.normals.clear();
                }
                m
            }
            Geo::Sphere { .. } | Geo::Cylinder { .. } => unreachable!("handled above"),
        };
        for name in &attr_names {
            match mesh.attributes.iter().find(|a| &a.name == name) {
                Some(a) if matches!(a.dim, 1 | 3) => {}
                Some(a) => {
                    return Err(p.err(format!(
                        "mesh attribute \"{name}\" has {} channels; mesh_attribute reads 1 or 3",
                        a.dim
                    )));
                }
                None => {
                    let have: Vec<&str> = mesh.attributes.iter().map(|a| a.name.as_str()).collect();
                    return Err(p.err(format!(
                        "the BSDF reads the mesh attribute \"{name}\" (mesh_attribute), which {} lacks (it has: {})",
                        mesh.name,
                        if have.is_empty() { "none".to_string() } else { have.join(", ") }
                    )));
                }
            }
        }
        mesh.bsdf = bsdf;
        mesh.flip_normals = flip_normals;
        if let Some((_, name)) = parent {
            mesh.name = format!("{INSTANCE_PREFIX}{name}: {}", mesh.name);
        }
        if let Some(e) = emitter {
            if mesh.indices.is_empty() {
                return Err(p.err("an area emitter needs a shape with at least one triangle"));
            }
            let shape = AreaShape::triangles(&mesh.positions, &mesh.indices);
            let area = shape.surface_area();
            if !(area > 0.0 && area.is_finite()) {
                return Err(p.err(format!(
                    "the area emitter's shape has surface area {area}; expected a positive, \
                     finite area (a zero-area light emits nothing)"
                )));
            }
            mesh.emitter = Some(self.area_emitter(e, shape)?);
        }
        self.meshes.push(mesh);
        Ok(())
    }

    /// `shapegroup` (`src/shapes/shapegroup.cpp`): a set of nested shapes that renders only
    /// through `instance`s. Like Mitsuba, it may not hold emitters, sensors or further
    /// groups/instances. Returns its member shapes.
    fn shapegroup(&mut self, idx: usize) -> crate::Result<Vec<usize>> {
        let g = self.g;
        let obj = &g.objs[idx];
        let p = Props::new(obj);
        let mut members = Vec::new();
        for prop in p.objects() {
            let c = g.resolve(prop)?.expect("object property");
            let child = &g.objs[c];
            match child.class {
                Class::Shape if child.ty == "shapegroup" || child.ty == "instance" => {
                    return Err(p.err_at(prop, "nested instancing is not permitted"));
                }
                Class::Shape => {
                    if g.objs[c]
                        .props
                        .iter()
                        .filter_map(|q| g.resolve(q).ok().flatten())
                        .any(|o| g.objs[o].class == Class::Emitter)
                    {
                        return Err(child
                            .loc
                            .err("shapegroup: instancing of emitters is not supported"));
                    }
                    p.consume(prop);
                    members.push(c);
                }
                _ => {
                    return Err(p.err_at(
                        prop,
                        format!(
                            "a shapegroup may only contain shapes, but {} was given",
                            child.what()
                        ),
                    ));
                }
            }
        }
        p.finish(g)?;
        Ok(members)
    }

    /// `instance` (`src/shapes/instance.cpp`): one referenced or nested `shapegroup` placed
    /// with the instance's `to_world`. ptlab **flattens** instances: each member shape is
    /// transformed by `instance.to_world · shape.to_world` into world-space triangles of
    /// the one BVH, so memory grows with the number of instances (`ptlab info` reports the
    /// flattened triangles and their bytes). Results equal Mitsuba's two-level instancing.
    fn instance(&mut self, idx: usize) -> crate::Result<()> {
        let g = self.g;
        let obj = &g.objs[idx];
        let p = Props::new(obj);
        let mut group = None;
        for prop in p.objects() {
            let c = g.resolve(prop)?.expect("object property");
            let child = &g.objs[c];
            if child.class != Class::Shape || child.ty != "shapegroup" {
                return Err(p.err_at(
                    prop,
                    format!(
                        "an instance must reference a shapegroup, but {} was given",
                        child.what()
                    ),
                ));
            }
            if group.replace(c).is_some() {
                return Err(p.err_at(prop, "an instance can reference only one shapegroup"));
            }
            p.consume(prop);
        }
        let Some(group) = group else {
            return Err(p.err("an instance needs a shapegroup (nested or <ref>)"));
        };
        let to_world = p.transform("to_world")?.unwrap_or(DMat4::IDENTITY);
        p.finish(g)?;
        let name = format!(
            "{} of {}",
            obj.id.as_deref().unwrap_or("(unnamed)"),
            g.objs[group].id.as_deref().unwrap_or("(unnamed group)")
        );
        for member in self.shapegroup(group)? {
            self.shape_in(member, Some((&to_world, &name)))?;
        }
        Ok(())
    }

    fn default_bsdf(&mut self, emitting: bool) -> u32 {
        let slot = usize::from(emitting);
        if let Some(i) = self.default_bsdf[slot] {
            return i;
        }
        let r = if emitting { 0.0 } else { 0.5 };
        self.bsdfs.push(Bsdf::Diffuse {
            reflectance: Texture::Constant(Rgb::splat(r)),
        });
        let i = (self.bsdfs.len() - 1) as u32;
        self.default_bsdf[slot] = Some(i);
        i
    }

    // ---------------------------------------------------------------- emitters

    /// `area` (`src/emitters/area.cpp`): `radiance` (default 1), no `to_world` of its own.
    fn area_emitter(&mut self, idx: usize, shape: AreaShape) -> crate::Result<u32> {
        self.once(idx)?;
        let obj = &self.g.objs[idx];
        let p = Props::new(obj);
        if obj.ty != "area" {
            return Err(p.err("only an \"area\" emitter can be attached to a shape"));
        }
        if p.has("to_world") {
            return Err(p.err(
                "found a 'to_world' transformation -- this is not allowed: the area light inherits it from its shape",
            ));
        }
        let radiance = self.color_param(&p, "radiance", 1.0)?;
        p.finish(self.g)?;
        self.emitters.push(Emitter::Area { radiance, shape });
        Ok((self.emitters.len() - 1) as u32)
    }

    /// Emitters outside shapes: `point` (`position` or `to_world`, `intensity` default 1),
    /// `constant` (`radiance` default 1), `envmap` (`filename`, `scale` default 1,
    /// `to_world`). At most one environment, as Mitsuba's `Scene` requires.
    fn emitter(&mut self, idx: usize) -> crate::Result<Emitter> {
        self.once(idx)?;
        let obj = &self.g.objs[idx];
        let p = Props::new(obj);
        let e = match obj.ty.as_str() {
            "point" => {
                let has_tw = p.has("to_world");
                let position = match p.point("position")? {
                    Some(pos) => {
                        if has_tw {
                            return Err(p.err(
                                "only one of the parameters 'position' and 'to_world' can be specified",
                            ));
                        }
                        pos.as_vec3()
                    }
                    None => Self::to_world(&p)?.transform_point3(Vec3::ZERO),
                };
                let intensity = self.color_param(&p, "intensity", 1.0)?;
                Emitter::Point {
                    position,
                    intensity,
                }
            }
            "spot" => self.spot_emitter(&p)?,
            "projector" => self.projector_emitter(&p)?,
            "directional" => self.directional_emitter(&p)?,
            "constant" => {
                let radiance = self.color_param(&p, "radiance", 1.0)?;
                Emitter::Constant { radiance }
            }
            "envmap" => {
                let scale = f32_of(p.float_or("scale", 1.0)?);
                let to_world = Self::to_world(&p)?;
                if let Some((f, prop)) = p.string("filter_type")? {
                    if f != "bilinear" {
                        return Err(p.err_at(
                            prop,
                            format!("filter_type \"{f}\" is not supported (only \"bilinear\", Mitsuba's default)"),
                        ));
                    }
                }
                if p.bool_or("mis_compensation", false)? {
                    return Err(p.err("mis_compensation is not supported"));
                }
                let (path, _) = self.filename(&p)?;
                p.finish(self.g)?;
                let env = Envmap::load(&path, scale, to_world)
                    .map_err(|e| p.err(format!("cannot load \"{}\": {e}", path.display())))?;
                Emitter::Envmap(env)
            }
            _ => {
                return Err(unsupported(
                    &p,
                    "emitter",
                    "area (inside a shape), point, spot, projector, directional, constant, envmap",
                ));
            }
        };
        p.finish(self.g)?;
        if matches!(e, Emitter::Constant { .. } | Emitter::Envmap(_)) {
            if self.has_environment {
                return Err(p.err("only one environment emitter can be specified per scene"));
            }
            self.has_environment = true;
        }
        Ok(e)
    }

    /// `spot` (`src/emitters/spot.cpp`): `to_world` (position and +Z axis), `intensity`
    /// (default 1), `cutoff_angle` (default 20°), `beam_width` (default ¾ of the cutoff).
    /// and the optional projected `texture`, which must be spatially varying (as Mitsuba
    /// requires).
    fn spot_emitter(&mut self, p: &Props) -> crate::Result<Emitter> {
        let texture = if p.has("texture") {
            let t = self.texture_param(p, "texture", 1.0)?;
            if !t.is_spatially_varying() {
                return Err(p.err(
                    "spot: the parameter 'texture' must be spatially varying (e.g. bitmap type)",
                ));
            }
            Some(t)
        } else {
            None
        };
        let to_world = Self::to_world(p)?;
        let intensity = self.color_param(p, "intensity", 1.0)?;
        let cutoff = p.float_or("cutoff_angle", 20.0)?;
        let beam = p.float_or("beam_width", cutoff * 3.0 / 4.0)?;
        if !(cutoff > 0.0 && cutoff <= 180.0) {
            return Err(p.err(format!(
                "spot: cutoff_angle = {cutoff} must be in (0, 180] degrees"
            )));
        }
        if !(beam >= 0.0 && beam.is_finite()) {
            return Err(p.err(format!(
                "spot: beam_width = {beam} must be a non-negative angle in degrees"
            )));
        }
        // Mitsuba's `falloff_curve` zeroes everything beyond the cutoff first, so a beam
        // width at or past the cutoff is a hard-edged cone: the same as `beam = cutoff`.
        let spot = crate::emitter::spot::Spot::new(
            to_world,
            intensity,
            cutoff as f32,
            beam.min(cutoff) as f32,
        );
        Ok(Emitter::Spot(match texture {
            Some(t) => spot.with_texture(t),
            None => spot,
        }))
    }

    /// `projector` (`src/emitters/projector.cpp`): `irradiance` (a texture or constant,
    /// required), `scale` (default 1), `to_world`, and the field of view as the
    /// `perspective` sensor's (`fov`/`fov_axis`/`focal_length`) on an image of the
    /// texture's aspect ratio.
    fn projector_emitter(&mut self, p: &Props) -> crate::Result<Emitter> {
        if !p.has("irradiance") {
            return Err(p.err("projector: the parameter 'irradiance' has not been specified"));
        }
        let irradiance = self.texture_param(p, "irradiance", 1.0)?;
        let scale = f32_of(p.float_or("scale", 1.0)?);
        if scale.is_nan() || scale < 0.0 {
            return Err(p.err(format!("projector: scale = {scale} must be non-negative")));
        }
        let to_world = Self::to_world(p)?;
        let (w, h) = irradiance.resolution();
        let fov_x = Self::fov_x(p, w as f64 / h as f64)?;
        if !(fov_x > 0.0 && fov_x < 180.0) {
            return Err(p.err(format!(
                "projector: the horizontal field of view ({fov_x}°) must be in the range (0, 180)"
            )));
        }
        Ok(Emitter::Projector(
            crate::emitter::projector::Projector::new(to_world, irradiance, fov_x, scale),
        ))
    }

    /// `directional` (`src/emitters/directional.cpp`): `irradiance` (default 1) and either
    /// `direction` (Mitsuba builds `to_world` as `Transform::to_frame(Frame(normalize(d)))`,
    /// whose +Z is `d`) or `to_world` (its +Z); the bounding sphere is fitted by
    /// `Scene::build`.
    fn directional_emitter(&mut self, p: &Props) -> crate::Result<Emitter> {
        let direction = match p.point("direction")? {
            Some(d) => {
                if p.has("to_world") {
                    return Err(p.err(
                        "only one of the parameters 'direction' and 'to_world' can be specified at the same time",
                    ));
                }
                d.as_vec3()
            }
            None => Self::to_world(p)?.transform_vector3(Vec3::Z),
        };
        let direction = direction.normalize();
        if !direction.is_finite() {
            return Err(p.err("directional: the direction must be a non-zero vector"));
        }
        let irradiance = self.color_param(p, "irradiance", 1.0)?;
        Ok(Emitter::Directional(
            crate::emitter::directional::Directional {
                direction,
                irradiance,
                bsphere_radius: 0.0,
            },
        ))
    }

    // ---------------------------------------------------------------- BSDFs

    fn bsdf_index(&mut self, idx: usize) -> crate::Result<u32> {
        if let Some(&i) = self.bsdf_index.get(&idx) {
            return Ok(i);
        }
        let before = self.attr_uses.len();
        let b = self.bsdf(idx)?;
        self.bsdfs.push(b);
        let i = (self.bsdfs.len() - 1) as u32;
        self.bsdf_index.insert(idx, i);
        let mut names: Vec<String> = self.attr_uses[before..].to_vec();
        names.sort();
        names.dedup();
        if !names.is_empty() {
            self.bsdf_attrs.insert(i, names);
        }
        Ok(i)
    }

    /// `eta`, `k` and `material` of `conductor`/`roughconductor` (`conductor.cpp`): the
    /// default material is `none`, a perfect mirror with η = 0, k = 1; explicit `eta`
    /// requires `material` to stay `none`; other names take Mitsuba's RGB values from
    /// [`named_conductors`] (every name Mitsuba 3.9.1 ships spectra for, case-sensitive as
    /// its file lookup).
    fn conductor_ior(&mut self, p: &Props) -> crate::Result<(Rgb, Rgb)> {
        let material = p.string("material")?;
        let name = material.map(|m| m.0).unwrap_or("none");
        if p.has("eta") || name == "none" {
            let eta = self.color_param(p, "eta", 0.0)?;
            let k = self.color_param(p, "k", 1.0)?;
            if name != "none" {
                return Err(p.err("should specify either (eta, k) or material, not both"));
            }
            Ok((eta, k))
        } else {
            let prop = material.expect("named material").1;
            if p.has("k") {
                return Err(p.err("should specify either (eta, k) or material, not both"));
            }
            match NAMED_CONDUCTORS.iter().find(|(n, _, _)| *n == name) {
                Some((_, eta, k)) => Ok((Rgb::from_array(*eta), Rgb::from_array(*k))),
                None => Err(p.err_at(
                    prop,
                    format!(
                        "unknown conductor material \"{name}\"; valid choices are: none, {}",
                        NAMED_CONDUCTORS
                            .iter()
                            .map(|(n, _, _)| *n)
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                )),
            }
        }
    }

    /// `distribution` (beckmann|ggx, default beckmann), `alpha` (default 0.1) or both
    /// `alpha_u` and `alpha_v`, as Mitsuba's `roughconductor.cpp`/`roughdielectric.cpp`
    /// constructors read them.
    fn microfacet_params(p: &Props) -> crate::Result<(MicrofacetKind, f64, f64)> {
        let distribution = Self::microfacet_kind(p)?;
        let (alpha_u, alpha_v) = if p.has("alpha_u") || p.has("alpha_v") {
            if !(p.has("alpha_u") && p.has("alpha_v")) {
                return Err(p.err("both 'alpha_u' and 'alpha_v' must be specified"));
            }
            if p.has("alpha") {
                return Err(p.err("specify either 'alpha' or 'alpha_u'/'alpha_v'"));
            }
            (p.float_or("alpha_u", 0.1)?, p.float_or("alpha_v", 0.1)?)
        } else {
            let a = p.float_or("alpha", 0.1)?;
            (a, a)
        };
        Ok((distribution, alpha_u, alpha_v))
    }

    /// `distribution`: beckmann|ggx, default beckmann.
    fn microfacet_kind(p: &Props) -> crate::Result<MicrofacetKind> {
        Ok(match p.string("distribution")? {
            None => MicrofacetKind::Beckmann,
            Some((d, prop)) => match d.to_ascii_lowercase().as_str() {
                "beckmann" => MicrofacetKind::Beckmann,
                "ggx" => MicrofacetKind::Ggx,
                _ => {
                    return Err(p.err_at(
                        prop,
                        format!("invalid distribution \"{d}\", must be \"beckmann\" or \"ggx\""),
                    ));
                }
            },
        })
    }

    /// An index of refraction as Mitsuba's `lookup_ior(props, name, default)`
    /// (`include/mitsuba/render/ior.h`): a `<float>`, or a `<string>` naming an entry of
    /// [`ior::IOR_DATA`] (case-insensitive); absent means the named `default`. Returned in
    /// f32, as Mitsuba's `ScalarFloat`.
    fn ior_param(p: &Props, name: &'static str, default: &str) -> crate::Result<f32> {
        let Some(prop) = p.get(name) else {
            return Ok(ior::lookup_ior(default).expect("default IOR names are in the table"));
        };
        match &prop.value {
            Value::Float(v) => Ok(f32_of(*v)),
            Value::Str(s) => ior::lookup_ior(s).ok_or_else(|| {
                p.err_at(
                    prop,
                    format!(
                        "unable to find an IOR value for \"{}\"; valid choices are: {}",
                        s.to_lowercase(),
                        ior::ior_names()
                    ),
                )
            }),
            other => Err(p.err_at(
                prop,
                format!(
                    "parameter \"{name}\" must be a <float> or a <string> naming a material, but a {} was given",
                    other.type_name()
                ),
            )),
        }
    }

    /// `eta = int_ior / ext_ior` of `dielectric`/`thindielectric` with Mitsuba's defaults
    /// `int_ior` = "bk7" (1.5046) and `ext_ior` = "air" (1.000277) (`dielectric.cpp`,
    /// `thindielectric.cpp` constructors), and their check that both are non-negative.
    fn dielectric_eta(p: &Props) -> crate::Result<f32> {
        let int_ior = Self::ior_param(p, "int_ior", "bk7")?;
        let ext_ior = Self::ior_param(p, "ext_ior", "air")?;
        if int_ior < 0.0 || ext_ior < 0.0 {
            return Err(p.err("the interior and exterior indices of refraction must be positive"));
        }
        Ok(int_ior / ext_ior)
    }

    /// BSDFs (`src/bsdfs/*.cpp`): `diffuse` (`reflectance` 0.5); `conductor`
    /// (`eta`/`k`/`material`, `specular_reflectance` 1); `roughconductor` (additionally
    /// `distribution` beckmann|ggx default beckmann, `alpha` 0.1 or `alpha_u` + `alpha_v`,
    /// `sample_visible` true); `dielectric` and `thindielectric` (`int_ior` "bk7",
    /// `ext_ior` "air", `specular_reflectance` 1, `specular_transmittance` 1);
    /// `roughdielectric` (those plus the microfacet parameters of `roughconductor`); `twosided`
    /// (one nested BSDF for both sides, or two, neither transmissive).
    fn bsdf(&mut self, idx: usize) -> crate::Result<Bsdf> {
        let g = self.g;
        let obj = &g.objs[idx];
        let p = Props::new(obj);
        let b = match obj.ty.as_str() {
            "diffuse" => Bsdf::Diffuse {
                reflectance: self.texture_param(&p, "reflectance", 0.5)?,
            },
            "conductor" => {
                let (eta, k) = self.conductor_ior(&p)?;
                Bsdf::Conductor {
                    eta,
                    k,
                    specular_reflectance: self.texture_param(&p, "specular_reflectance", 1.0)?,
                }
            }
            "roughconductor" => {
                let (eta, k) = self.conductor_ior(&p)?;
                let (distribution, alpha_u, alpha_v) = self.microfacet_textures(&p)?;
                Bsdf::RoughConductor {
                    distribution,
                    alpha_u,
                    alpha_v,
                    eta,
                    k,
                    specular_reflectance: self.texture_param(&p, "specular_reflectance", 1.0)?,
                    sample_visible: p.bool_or("sample_visible", true)?,
                }
            }
            // `dielectric.cpp`: IORs as above; `specular_reflectance` and
            // `specular_transmittance` default to 1 (Mitsuba leaves the texture unset and
            // uses 1).
            "dielectric" => Bsdf::Dielectric {
                eta: Self::dielectric_eta(&p)?,
                specular_reflectance: self.texture_param(&p, "specular_reflectance", 1.0)?,
                specular_transmittance: self.texture_param(&p, "specular_transmittance", 1.0)?,
            },
            // `thindielectric.cpp`: the same parameters and defaults as `dielectric`.
            "thindielectric" => Bsdf::ThinDielectric {
                eta: Self::dielectric_eta(&p)?,
                specular_reflectance: self.texture_param(&p, "specular_reflectance", 1.0)?,
                specular_transmittance: self.texture_param(&p, "specular_transmittance", 1.0)?,
            },
            // `roughdielectric.cpp`: IORs as `dielectric` but they must also differ;
            // microfacet parameters as `roughconductor` (beckmann, alpha 0.1,
            // sample_visible true); `specular_*` default 1.
            "roughdielectric" => {
                let int_ior = Self::ior_param(&p, "int_ior", "bk7")?;
                let ext_ior = Self::ior_param(&p, "ext_ior", "air")?;
                if int_ior < 0.0 || ext_ior < 0.0 || int_ior == ext_ior {
                    return Err(p.err(
                        "the interior and exterior indices of refraction must be positive and differ",
                    ));
                }
                let (distribution, alpha_u, alpha_v) = self.microfacet_textures(&p)?;
                Bsdf::RoughDielectric {
                    distribution,
                    alpha_u,
                    alpha_v,
                    eta: int_ior / ext_ior,
                    specular_reflectance: self.texture_param(&p, "specular_reflectance", 1.0)?,
                    specular_transmittance: self.texture_param(
                        &p,
                        "specular_transmittance",
                        1.0,
                    )?,
                    sample_visible: p.bool_or("sample_visible", true)?,
                }
            }
            "twosided" => {
                let mut sides = Vec::new();
                for prop in p.objects() {
                    let c = g.resolve(prop)?.expect("object property");
                    if g.objs[c].class != Class::Bsdf {
                        continue;
                    }
                    p.consume(prop);
                    if sides.len() == 2 {
                        return Err(p.err_at(prop, "cannot take more than two nested BSDFs"));
                    }
                    if g.objs[c].ty == "twosided" {
                        return Err(
                            p.err_at(prop, "a twosided BSDF cannot contain another twosided BSDF")
                        );
                    }
                    let side = self.bsdf(c)?;
                    // `twosided.cpp`: "Only materials without a transmission component can
                    // be nested!"
                    if side.has_transmission() {
                        return Err(p.err_at(
                            prop,
                            "only materials without a transmission component can be nested in a twosided BSDF",
                        ));
                    }
                    sides.push(side);
                }
                match sides.len() {
                    0 => return Err(p.err("needs a nested BSDF")),
                    1 => {
                        let f = Box::new(sides.pop().expect("one side"));
                        Bsdf::TwoSided {
                            front: f.clone(),
                            back: f,
                        }
                    }
                    _ => {
                        let back = Box::new(sides.pop().expect("two sides"));
                        let front = Box::new(sides.pop().expect("two sides"));
                        Bsdf::TwoSided { front, back }
                    }
                }
            }
            "plastic" | "roughplastic" | "mask" => self.coated_or_mask_bsdf(&p)?,
            "bumpmap" => self.bumpmap_bsdf(&p)?,
            "normalmap" => self.normalmap_bsdf(&p)?,
            "blendbsdf" => self.blend_bsdf(&p)?,
            "pplastic" => self.pplastic_bsdf(&p)?,
            _ => {
                return Err(unsupported(
                    &p,
                    "bsdf",
                    "diffuse, conductor, roughconductor, dielectric, thindielectric, roughdielectric, twosided, plastic, roughplastic, mask, bumpmap, normalmap, blendbsdf, pplastic",
                ));
            }
        };
        p.finish(g)?;
        Ok(b)
    }

    /// `plastic`, `roughplastic` (`plastic.cpp`, `roughplastic.cpp`) and `mask`
    /// (`mask.cpp`).
    ///
    /// Plastics: `int_ior` default "polypropylene" (1.49), `ext_ior` "air" (1.000277), both
    /// non-negative (and different for `roughplastic`); `diffuse_reflectance` 0.5;
    /// `specular_reflectance` unset = 1; `nonlinear` false. `roughplastic` adds the microfacet
    /// parameters of `roughconductor` (beckmann, `alpha` 0.1, `sample_visible` true) and, as
    /// Mitsuba, refuses anisotropic roughness.
    ///
    /// Mask: `opacity` (float or texture, default 0.5) and exactly one nested BSDF.
    fn coated_or_mask_bsdf(&mut self, p: &Props) -> crate::Result<Bsdf> {
        let ty = p.obj.ty.as_str();
        if ty == "mask" {
            let opacity = self.texture_param(p, "opacity", 0.5)?;
            let nested = self.one_nested_bsdf(
                p,
                "cannot specify more than one child BSDF",
                "child BSDF not specified",
            )?;
            return Ok(Bsdf::Mask {
                opacity,
                nested: Box::new(nested),
            });
        }
        let int_ior = Self::ior_param(p, "int_ior", "polypropylene")?;
        let ext_ior = Self::ior_param(p, "ext_ior", "air")?;
        let rough = ty == "roughplastic";
        if int_ior < 0.0 || ext_ior < 0.0 || (rough && int_ior == ext_ior) {
            return Err(p.err(if rough {
                "the interior and exterior indices of refraction must be positive and differ"
            } else {
                "the interior and exterior indices of refraction must be positive"
            }));
        }
        let eta = int_ior / ext_ior;
        let diffuse_reflectance = self.texture_param(p, "diffuse_reflectance", 0.5)?;
        let specular_reflectance = self.texture_param(p, "specular_reflectance", 1.0)?;
        let nonlinear = p.bool_or("nonlinear", false)?;
        if !rough {
            return Ok(Bsdf::Plastic(Box::new(Plastic::new(
                diffuse_reflectance,
                specular_reflectance,
                eta,
                nonlinear,
            ))));
        }
        let (distribution, alpha_u, alpha_v) = Self::microfacet_params(p)?;
        if alpha_u != alpha_v {
            return Err(p.err(
                "the roughplastic plugin does not support anisotropic microfacet distributions",
            ));
        }
        Ok(Bsdf::RoughPlastic(Box::new(RoughPlastic::new(
            distribution,
            f32_of(alpha_u),
            p.bool_or("sample_visible", true)?,
            eta,
            diffuse_reflectance,
            specular_reflectance,
            nonlinear,
        ))))
    }

    // ---------------------------------------------------------------- textures

    fn to_uv(p: &Props) -> crate::Result<crate::math::Mat3> {
        Ok(transform::to_uv(
            &p.transform("to_uv")?.unwrap_or(DMat4::IDENTITY),
        ))
    }

    /// Textures (`src/textures/*.cpp`): `bitmap` (`filename`, `raw` false, `filter_type`
    /// bilinear|nearest, `wrap_mode` repeat|mirror|clamp, `to_uv`) and `checkerboard`
    /// (`color0` 0.4, `color1` 0.2, `to_uv`).
    fn texture(&mut self, idx: usize) -> crate::Result<Texture> {
        if let Some(t) = self.textures.get(&idx) {
            if let Texture::MeshAttribute { name, .. } = t {
                self.attr_uses.push(name.clone());
            }
            return Ok(t.clone());
        }
        let g = self.g;
        let obj = &g.objs[idx];
        let p = Props::new(obj);
        let t = match obj.ty.as_str() {
            "bitmap" => {
                let raw = p.bool_or("raw", false)?;
                let filter = match p.string("filter_type")? {
                    None => TexFilter::Bilinear,
                    Some(("bilinear", _)) => TexFilter::Bilinear,
                    Some(("nearest", _)) => TexFilter::Nearest,
                    Some((f, prop)) => {
                        return Err(p.err_at(
                            prop,
                            format!(
                                "invalid filter_type \"{f}\", must be \"bilinear\" or \"nearest\""
                            ),
                        ));
                    }
                };
                let wrap = match p.string("wrap_mode")? {
                    None => WrapMode::Repeat,
                    Some(("repeat", _)) => WrapMode::Repeat,
                    Some(("mirror", _)) => WrapMode::Mirror,
                    Some(("clamp", _)) => WrapMode::Clamp,
                    Some((w, prop)) => {
                        return Err(p.err_at(
                            prop,
                            format!("invalid wrap_mode \"{w}\", must be \"repeat\", \"mirror\" or \"clamp\""),
                        ));
                    }
                };
                let to_uv = Self::to_uv(&p)?;
                let (path, _) = self.filename(&p)?;
                p.finish(g)?;
                let options = BitmapOptions {
                    raw,
                    filter,
                    wrap,
                    to_uv,
                };
                Texture::load_bitmap(&path, options)
                    .map_err(|e| p.err(format!("cannot load \"{}\": {e}", path.display())))?
            }
            "checkerboard" => Texture::Checkerboard {
                color0: self.color_param(&p, "color0", 0.4)?,
                color1: self.color_param(&p, "color1", 0.2)?,
                to_uv: Self::to_uv(&p)?,
            },
            // `src/textures/mesh_attribute.cpp`: `name` (required, `vertex_*` or `face_*`),
            // `scale` 1.
            "mesh_attribute" => {
                let Some((name, prop)) = p.string("name")? else {
                    return Err(
                        p.err("mesh_attribute: the parameter 'name' has not been specified")
                    );
                };
                if !name.starts_with("vertex_") && !name.starts_with("face_") {
                    return Err(p.err_at(
                        prop,
                        format!(
                            "invalid mesh attribute name: must start with either \"vertex_\" or \"face_\" but was \"{name}\""
                        ),
                    ));
                }
                let scale = f32_of(p.float_or("scale", 1.0)?);
                let slot = match self.attribute_names.iter().position(|n| n == name) {
                    Some(i) => i,
                    None => {
                        if self.attribute_names.len() == crate::texture::MAX_ATTRIBUTE_SLOTS {
                            return Err(p.err(format!(
                                "mesh_attribute: at most {} distinct attribute names per scene are supported",
                                crate::texture::MAX_ATTRIBUTE_SLOTS
                            )));
                        }
                        self.attribute_names.push(name.to_string());
                        self.attribute_names.len() - 1
                    }
                };
                self.attr_uses.push(name.to_string());
                Texture::MeshAttribute {
                    name: name.to_string(),
                    slot: slot as u32,
                    scale,
                }
            }
            _ => {
                return Err(unsupported(
                    &p,
                    "texture",
                    "bitmap, checkerboard, mesh_attribute",
                ));
            }
        };
        p.finish(g)?;
        self.textures.insert(idx, t.clone());
        Ok(t)
    }

    // ---------------------------------------------------------------- sensor

    /// Mitsuba's `parse_fov` (`sensor.h`), shared by `perspective`/`thinlens` and
    /// `projector`: `fov` along `fov_axis` (default x) or `focal_length` (default 50mm, a
    /// diagonal fov on 36×24 mm film); the horizontal field of view in degrees for an image
    /// of aspect `width / height`.
    fn fov_x(p: &Props, aspect: f64) -> crate::Result<f32> {
        let f = Self::fov_spec(p)?;
        Ok(camera::fov_x_from_axis(f.fov_deg, f.axis, aspect as f32))
    }

    /// The `fov` and its axis as given (a `focal_length` as its diagonal fov), before the
    /// film's aspect turns them into a horizontal fov.
    fn fov_spec(p: &Props) -> crate::Result<camera::FovSpec> {
        if p.has("fov") && p.has("focal_length") {
            return Err(
                p.err("specify either a focal length ('focal_length') or a field of view ('fov')")
            );
        }
        let (fov, axis) = match p.float("fov")? {
            Some(f) => {
                let axis = match p.string("fov_axis")? {
                    None => FovAxis::X,
                    Some((a, prop)) => FovAxis::parse(&a.to_ascii_lowercase()).ok_or_else(|| {
                        p.err_at(
                            prop,
                            format!("fov_axis \"{a}\" must be one of 'smaller', 'larger', 'diagonal', 'x' or 'y'"),
                        )
                    })?,
                };
                (f, axis)
            }
            None => {
                let f = p.string("focal_length")?;
                let text = f.map(|f| f.0).unwrap_or("50mm");
                let num = text.strip_suffix("mm").unwrap_or(text);
                let mm = super::mitsuba::parse_float(num)
                    .filter(|v| *v > 0.0)
                    .ok_or_else(|| {
                        p.err(format!(
                        "could not parse the focal length \"{text}\" (must be of the form <x>mm)"
                    ))
                    })?;
                let diag = (36.0f64 * 36.0 + 24.0 * 24.0).sqrt();
                (
                    2.0 * (diag / (2.0 * mm)).atan().to_degrees(),
                    FovAxis::Diagonal,
                )
            }
        };
        Ok(camera::FovSpec {
            fov_deg: fov as f32,
            axis,
        })
    }

    /// `perspective` (`src/sensors/perspective.cpp`, `src/render/sensor.cpp`): `fov` with
    /// `fov_axis` (default x) or `focal_length` (default 50mm, a diagonal fov on 36×24 mm
    /// film), `near_clip` 0.01, `far_clip` 10000, `to_world` without scale; a nested film
    /// and sampler (default `independent`, 4 samples).
    fn sensor(&mut self, idx: usize) -> crate::Result<()> {
        let g = self.g;
        let obj = &g.objs[idx];
        if self.sensor.is_some() {
            return Err(obj
                .loc
                .err("more than one <sensor>: ptlab renders a single camera"));
        }
        let p = Props::new(obj);
        if !matches!(obj.ty.as_str(), "perspective" | "thinlens" | "orthographic") {
            return Err(unsupported(
                &p,
                "sensor",
                "perspective, thinlens, orthographic",
            ));
        }
        let orthographic = obj.ty == "orthographic";
        let mut film = None;
        let mut sampler = None;
        for prop in p.objects() {
            let c = g.resolve(prop)?.expect("object property");
            match g.objs[c].class {
                Class::Film => {
                    if film.replace(c).is_some() {
                        return Err(p.err_at(prop, "only one <film> per sensor"));
                    }
                    p.consume(prop);
                }
                Class::Sampler => {
                    if sampler.replace(c).is_some() {
                        return Err(p.err_at(prop, "only one <sampler> per sensor"));
                    }
                    p.consume(prop);
                }
                _ => {}
            }
        }
        // `Sensor::Sensor` (`src/render/sensor.cpp`): without a nested film, an `hdrfilm`
        // with its defaults (768 × 576, gaussian rfilter).
        let film = match film {
            Some(f) => self.film(f)?,
            None => FilmDesc {
                width: 768,
                height: 576,
                filter: Filter::MITSUBA_DEFAULT,
            },
        };
        let (sampler, spp, sampler_params) = match sampler {
            Some(s) => self.sampler(s)?,
            None => ("independent".to_string(), 4, Default::default()),
        };
        let to_world = Self::to_world(&p)?;
        if !orthographic && transform::has_scale(&to_world) {
            return Err(
                p.err("scale factors in the camera-to-world transformation are not allowed")
            );
        }
        let aspect = film.width as f64 / film.height as f64;
        if orthographic {
            return self.orthographic_sensor(&p, to_world, film, spp, sampler, sampler_params);
        }
        let fov_spec = Self::fov_spec(&p)?;
        let fov_x = camera::fov_x_from_axis(fov_spec.fov_deg, fov_spec.axis, aspect as f32);
        if !(fov_x > 0.0 && fov_x < 180.0) {
            return Err(p.err(format!(
                "the horizontal field of view ({fov_x}°) must be in the range (0, 180)"
            )));
        }
        let near_clip = f32_of(p.float_or("near_clip", 1e-2)?);
        let far_clip = f32_of(p.float_or("far_clip", 1e4)?);
        if near_clip.is_nan() || near_clip <= 0.0 {
            return Err(p.err("the 'near_clip' parameter must be greater than zero"));
        }
        if near_clip >= far_clip {
            return Err(p.err("the 'near_clip' parameter must be smaller than 'far_clip'"));
        }
        // `ProjectiveCamera` reads `focus_distance` (default `far_clip`) for every projective
        // camera; only `thinlens` uses it. Shutter times only matter for motion.
        let focus_distance = f32_of(p.float_or("focus_distance", far_clip as f64)?);
        let lens = if obj.ty == "thinlens" {
            Some(Self::thin_lens(&p, focus_distance)?)
        } else {
            None
        };
        p.float("shutter_open")?;
        p.float("shutter_close")?;
        for name in ["principal_point_offset_x", "principal_point_offset_y"] {
            if p.float(name)?.unwrap_or(0.0) != 0.0 {
                return Err(p.err(format!("{name} is not supported (only 0)")));
            }
        }
        p.finish(g)?;
        self.sensor = Some(SensorDesc {
            camera: Camera {
                to_world,
                fov_x_deg: fov_x,
                near_clip,
                far_clip,
                width: film.width,
                height: film.height,
                lens,
                orthographic: false,
                fov_spec: Some(fov_spec),
            },
            film,
            spp,
            sampler,
            sampler_params,
        });
        Ok(())
    }

    /// `thinlens` (`src/sensors/thinlens.cpp`): `aperture_radius` is required (Mitsuba's
    /// `props.get` without default) and 0 becomes `dr::Epsilon<float>` (2⁻²⁴), as there.
    fn thin_lens(p: &Props, focus_distance: f32) -> crate::Result<ThinLens> {
        let Some(r) = p.float("aperture_radius")? else {
            return Err(p.err("thinlens: the parameter \"aperture_radius\" is required"));
        };
        if !(r.is_finite() && r >= 0.0) {
            return Err(p.err(format!(
                "thinlens: aperture_radius = {r} must be finite and non-negative"
            )));
        }
        if !(focus_distance.is_finite() && focus_distance > 0.0) {
            return Err(p.err(format!(
                "thinlens: focus_distance = {focus_distance} must be positive"
            )));
        }
        let aperture_radius = if r == 0.0 {
            f32::EPSILON / 2.0
        } else {
            r as f32
        };
        Ok(ThinLens {
            aperture_radius,
            focus_distance,
        })
    }

    /// `hdrfilm` (`src/films/hdrfilm.cpp`): `width` 768, `height` 576, `pixel_format`
    /// rgb|rgba, `component_format` and `file_format` (storage only), no crop, no
    /// `sample_border`; rfilter as [`Builder::rfilter`], default gaussian as Mitsuba's.
    fn film(&mut self, idx: usize) -> crate::Result<FilmDesc> {
        let g = self.g;
        let obj = &g.objs[idx];
        let p = Props::new(obj);
        if obj.ty != "hdrfilm" {
            return Err(unsupported(&p, "film", "hdrfilm"));
        }
        let dim = |name: &'static str, default: i64| -> crate::Result<u32> {
            let v = p.int_or(name, default)?;
            if !(1..=65536).contains(&v) {
                return Err(p.err(format!("{name} = {v} is out of range (1 to 65536)")));
            }
            Ok(v as u32)
        };
        let width = dim("width", 768)?;
        let height = dim("height", 576)?;
        crate::film::check_memory(width, height).map_err(|e| p.err(e.to_string()))?;
        if let Some((f, prop)) = p.string("pixel_format")? {
            if !matches!(f.to_ascii_lowercase().as_str(), "rgb" | "rgba") {
                return Err(p.err_at(
                    prop,
                    format!("pixel_format \"{f}\" is not supported (rgb or rgba)"),
                ));
            }
        }
        if let Some((f, prop)) = p.string("component_format")? {
            if !matches!(
                f.to_ascii_lowercase().as_str(),
                "float16" | "float32" | "uint32"
            ) {
                return Err(p.err_at(prop, format!("invalid component_format \"{f}\"")));
            }
        }
        if let Some((f, prop)) = p.string("file_format")? {
            if !matches!(f.to_ascii_lowercase().as_str(), "openexr" | "exr") {
                return Err(p.err_at(
                    prop,
                    format!("file_format \"{f}\" is not supported (openexr)"),
                ));
            }
        }
        let crop = [
            ("crop_offset_x", 0),
            ("crop_offset_y", 0),
            ("crop_width", width as i64),
            ("crop_height", height as i64),
        ];
        for (name, full) in crop {
            if p.int_or(name, full)? != full {
                return Err(p.err(format!("{name}: crop windows are not supported")));
            }
        }
        if p.bool_or("sample_border", false)? {
            return Err(p.err("sample_border is not supported"));
        }
        let mut filter = None;
        for prop in p.objects() {
            let c = g.resolve(prop)?.expect("object property");
            if g.objs[c].class != Class::RFilter {
                continue;
            }
            p.consume(prop);
            if filter.is_some() {
                return Err(p.err_at(prop, "only one <rfilter> per film"));
            }
            filter = Some(self.rfilter(c)?);
        }
        // `Film::Film` (`src/render/film.cpp`): without a nested rfilter, a `gaussian` with
        // its defaults.
        let filter = filter.unwrap_or(Filter::MITSUBA_DEFAULT);
        p.finish(g)?;
        Ok(FilmDesc {
            width,
            height,
            filter,
        })
    }

    /// Reconstruction filters (`src/rfilters/*.cpp`), all sampled by filter importance
    /// sampling (`film::filter`): `box`, `tent` (`radius` 1) and `gaussian` (`stddev` 0.5,
    /// truncated at 4·stddev). Filters with negative lobes cannot be sampled with weight 1
    /// and are rejected.
    fn rfilter(&mut self, idx: usize) -> crate::Result<Filter> {
        let g = self.g;
        let f = &g.objs[idx];
        let p = Props::new(f);
        let positive = |name: &'static str, default: f64| -> crate::Result<f32> {
            let v = p.float_or(name, default)?;
            if !(v.is_finite() && v > 0.0 && v <= 64.0) {
                return Err(p.err(format!(
                    "rfilter \"{}\": {name} = {v} must be positive and at most 64 pixels",
                    f.ty
                )));
            }
            Ok(v as f32)
        };
        let filter = match f.ty.as_str() {
            "box" => Filter::Box,
            "tent" => Filter::Tent {
                radius: positive("radius", 1.0)?,
            },
            "gaussian" => Filter::Gaussian {
                stddev: positive("stddev", 0.5)?,
            },
            "mitchell" | "catmullrom" | "lanczos" => {
                return Err(f.loc.err(format!(
                    "rfilter \"{}\" has negative lobes, which filter importance sampling (ptlab's \
                     film) cannot reproduce; use box, tent or gaussian",
                    f.ty
                )));
            }
            _ => return Err(unsupported(&p, "rfilter", "box, tent, gaussian")),
        };
        p.finish(g)?;
        Ok(filter)
    }

    /// Samplers (`src/samplers/*.cpp`): type, `sample_count` (default 4), `seed` (0),
    /// `jitter` (true; stratified, multijitter, orthogonal) and `strength` (2; orthogonal),
    /// the default sampler of `ptlab render` (`sampler::registry`, same names).
    fn sampler(&mut self, idx: usize) -> crate::Result<(String, u32, super::SceneSamplerParams)> {
        let obj = &self.g.objs[idx];
        let p = Props::new(obj);
        let ty = obj.ty.as_str();
        if ![
            "independent",
            "stratified",
            "multijitter",
            "orthogonal",
            "ldsampler",
        ]
        .contains(&ty)
        {
            return Err(unsupported(
                &p,
                "sampler",
                "independent, stratified, multijitter, orthogonal, ldsampler",
            ));
        }
        let spp = p.int_or("sample_count", 4)?;
        if !(1..=u32::MAX as i64).contains(&spp) {
            return Err(p.err(format!(
                "sample_count = {spp} is out of range (expected 1 to {})",
                u32::MAX
            )));
        }
        let mut params = super::SceneSamplerParams::default();
        if let Some(seed) = p.int("seed")? {
            if seed < 0 {
                return Err(p.err(format!("seed = {seed} must be non-negative")));
            }
            params.seed = seed as u64;
        }
        if ty != "independent" && ty != "ldsampler" {
            params.jitter = Some(p.bool_or("jitter", true)?);
        }
        if ty == "orthogonal" {
            let s = p.int_or("strength", 2)?;
            if !(2..=8).contains(&s) {
                return Err(p.err(format!("strength = {s} is out of range (expected 2 to 8)")));
            }
            params.strength = Some(s as u32);
        }
        p.finish(self.g)?;
        Ok((ty.to_string(), spp as u32, params))
    }
}
