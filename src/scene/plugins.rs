//! Instantiation of the parsed Mitsuba objects: the graph walk. It visits the scene's
//! objects (refs, ids, nesting, each shape/emitter attached once, shape groups and
//! instances, the one sensor and environment), and builds each object with its kind's
//! registry (`bsdf::PLUGINS`, `texture::PLUGINS`, `emitter::PLUGINS`, `shapes::PLUGINS`,
//! `camera::SENSORS`, `film::PLUGINS`, `film::filter::PLUGINS`, `sampler::PLUGINS`;
//! [`registry`]): each plugin reads its own parameters, with Mitsuba 3's names, defaults
//! and messages, in its module beside its implementation (Mitsuba's one plugin per file).
//! Anything else is an error naming the plugin or parameter and its file and line (an
//! unsupported plugin inside a top-level object nothing references is a warning).
//! Integrators `path`, `direct` and `aov` are read side by side in `plugins/integrators.rs`.

use super::camera::{self, Camera};
use super::mitsuba::hash_chunk;
use super::props::{Class, Graph, Prop, Props, Value, suggestion};
use super::{
    FilmDesc, Filter, Fnv1a, INSTANCE_PREFIX, IntegratorDesc, Mesh, SceneDesc, Sphere, shapes,
    transform,
};
use crate::bsdf::Bsdf;
use crate::emitter::{AreaShape, Emitter};
use crate::math::{Mat4, Rgb};
use crate::texture::Texture;
use glam::DMat4;
use shapes::Geometry;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

mod integrators;
pub(crate) mod registry;

struct SensorDesc {
    camera: Camera,
    film: FilmDesc,
    spp: u32,
    sampler: String,
    sampler_params: super::SceneSamplerParams,
}

/// The graph walk's state, and what plugin constructors (each kind's `PLUGINS` registry)
/// use to read parameters and build nested objects.
pub(crate) struct Builder<'g> {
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

/// The unsupported-plugin error: `unsupported bsdf plugin "x" (did you mean …?) (ptlab
/// supports a, b, c)`, at the object's line; [`is_unsupported_plugin`] recognises it.
pub(crate) fn unsupported(p: &Props, class: &str, supported: &str) -> crate::Error {
    let hint = suggestion(&p.obj.ty, supported.split(", "));
    p.obj.loc.err(format!(
        "unsupported {class} plugin \"{}\"{hint} (ptlab supports {supported})",
        p.obj.ty
    ))
}

impl<'g> Builder<'g> {
    /// The object graph (for constructors that walk their nested objects).
    pub(crate) fn graph(&self) -> &'g Graph {
        self.g
    }
}

impl Builder<'_> {
    /// Resolves a file parameter like Mitsuba's file resolver, reads it and adds it to the
    /// content hash.
    pub(crate) fn read_file(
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

    pub(crate) fn filename(&mut self, p: &Props) -> crate::Result<(PathBuf, Vec<u8>)> {
        let Some((name, prop)) = p.string("filename")? else {
            return Err(p.err("the parameter \"filename\" is required"));
        };
        self.read_file(p, prop, name)
    }

    /// The object a nested/ref property designates, which must be of `class`.
    pub(crate) fn child_of_class(
        &self,
        p: &Props,
        prop: &Prop,
        class: Class,
    ) -> crate::Result<usize> {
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
    pub(crate) fn texture_param(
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
    pub(crate) fn color_param(
        &mut self,
        p: &Props,
        name: &'static str,
        default: f32,
    ) -> crate::Result<Rgb> {
        if let Some(prop) = p.obj.props.iter().find(|q| q.name == name)
            && matches!(prop.value, Value::Object(_) | Value::Ref(_))
        {
            p.get(name);
            return Err(p.err_at(
                    prop,
                    format!(
                        "parameter \"{name}\" must be a constant colour (<rgb>, constant <spectrum> or <float>); textures are not supported here"
                    ),
                ));
        }
        match self.texture_param(p, name, default)? {
            Texture::Constant(c) => Ok(c),
            _ => unreachable!("non-object values are constants"),
        }
    }

    pub(crate) fn to_world(p: &Props) -> crate::Result<Mat4> {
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
        let geo = shapes::PLUGINS.build(self, &p)?;
        // File names are read before `finish` so that "filename" counts as used.
        let file = match geo {
            Geometry::File { .. } | Geometry::Serialized { .. } => Some(self.filename(&p)?),
            _ => None,
        };
        p.finish(g)?;

        let bsdf = match bsdf {
            Some(b) => self.bsdf_index(b)?,
            None => self.default_bsdf(emitter.is_some()),
        };
        let wrap = |e: String| p.err(e);
        let attr_names = self.bsdf_attrs.get(&bsdf).cloned().unwrap_or_default();
        if !attr_names.is_empty()
            && matches!(geo, Geometry::Sphere { .. } | Geometry::Cylinder { .. })
        {
            return Err(p.err(format!(
                "the BSDF reads the mesh attribute \"{}\" (mesh_attribute), but a {} has no attributes",
                attr_names[0], obj.ty
            )));
        }
        if let Geometry::Sphere { center, radius } = geo {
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
        if let Geometry::Cylinder { p0, p1, radius } = geo {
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
            Geometry::File {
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
            Geometry::Serialized {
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
            Geometry::Rectangle => shapes::rectangle(&to_world),
            Geometry::Disk => shapes::disk(&to_world),
            Geometry::Cube { face_normals } => {
                let mut m = shapes::cube(&to_world);
                if face_normals {
                    m.normals.clear();
                }
                m
            }
            Geometry::Sphere { .. } | Geometry::Cylinder { .. } => unreachable!("handled above"),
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

    /// The `area` emitter nested in a shape ([`crate::emitter::area::from_props`]), given
    /// the shape's geometry; each emitter object is attached once.
    fn area_emitter(&mut self, idx: usize, shape: AreaShape) -> crate::Result<u32> {
        self.once(idx)?;
        let g = self.g;
        let obj = &g.objs[idx];
        let p = Props::new(obj);
        if obj.ty != "area" {
            return Err(p.err("only an \"area\" emitter can be attached to a shape"));
        }
        let e = crate::emitter::area::from_props(self, &p, shape)?;
        p.finish(g)?;
        self.emitters.push(e);
        Ok((self.emitters.len() - 1) as u32)
    }

    /// An emitter outside shapes by its plugin's constructor ([`crate::emitter::PLUGINS`]).
    /// At most one environment, as Mitsuba's `Scene` requires.
    fn emitter(&mut self, idx: usize) -> crate::Result<Emitter> {
        self.once(idx)?;
        let g = self.g;
        let p = Props::new(&g.objs[idx]);
        let e = crate::emitter::PLUGINS.build(self, &p)?;
        p.finish(g)?;
        if matches!(e, Emitter::Constant { .. } | Emitter::Envmap(_)) {
            if self.has_environment {
                return Err(p.err("only one environment emitter can be specified per scene"));
            }
            self.has_environment = true;
        }
        Ok(e)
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

    /// A BSDF by its plugin's constructor ([`crate::bsdf::PLUGINS`]); every parameter
    /// must have been used.
    pub(crate) fn bsdf(&mut self, idx: usize) -> crate::Result<Bsdf> {
        let g = self.g;
        let p = Props::new(&g.objs[idx]);
        let b = crate::bsdf::PLUGINS.build(self, &p)?;
        p.finish(g)?;
        Ok(b)
    }

    /// The one nested BSDF of an adapter (`mask`, `bumpmap`, `normalmap`), with the
    /// plugin's own Mitsuba messages for a second child (`too_many`, at its line) and for
    /// none (`missing`).
    pub(crate) fn one_nested_bsdf(
        &mut self,
        p: &Props,
        too_many: &str,
        missing: &str,
    ) -> crate::Result<Bsdf> {
        let g = self.g;
        let mut nested = None;
        for prop in p.objects() {
            let c = g.resolve(prop)?.expect("object property");
            if g.objs[c].class != Class::Bsdf {
                continue;
            }
            p.consume(prop);
            if nested.is_some() {
                return Err(p.err_at(prop, too_many));
            }
            nested = Some(self.bsdf(c)?);
        }
        nested.ok_or_else(|| p.err(missing))
    }

    // ---------------------------------------------------------------- textures

    /// A texture by its plugin's constructor ([`crate::texture::PLUGINS`]), once per
    /// object (a `mesh_attribute` counts as used by the BSDF being built each time).
    pub(crate) fn texture(&mut self, idx: usize) -> crate::Result<Texture> {
        if let Some(t) = self.textures.get(&idx) {
            if let Texture::MeshAttribute { name, .. } = t {
                self.attr_uses.push(name.clone());
            }
            return Ok(t.clone());
        }
        let g = self.g;
        let p = Props::new(&g.objs[idx]);
        let t = crate::texture::PLUGINS.build(self, &p)?;
        p.finish(g)?;
        self.textures.insert(idx, t.clone());
        Ok(t)
    }

    /// The scene's attribute slot of mesh attribute `name` (a new one on first use; at
    /// most [`crate::texture::MAX_ATTRIBUTE_SLOTS`]), noted as used by the BSDF being
    /// built.
    pub(crate) fn attribute_slot(&mut self, p: &Props, name: &str) -> crate::Result<u32> {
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
        Ok(slot as u32)
    }

    // ---------------------------------------------------------------- sensor

    /// The one sensor by its plugin's constructor ([`camera::SENSORS`]), after its nested
    /// film and sampler (default `independent`, 4 samples) and its `to_world`.
    fn sensor(&mut self, idx: usize) -> crate::Result<()> {
        let g = self.g;
        let obj = &g.objs[idx];
        if self.sensor.is_some() {
            return Err(obj
                .loc
                .err("more than one <sensor>: ptlab renders a single camera"));
        }
        let p = Props::new(obj);
        let ctor = *camera::SENSORS.find(&p)?;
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
        let camera = ctor(
            &p,
            camera::SensorBase {
                to_world,
                width: film.width,
                height: film.height,
            },
        )?;
        p.finish(g)?;
        self.sensor = Some(SensorDesc {
            camera,
            film,
            spp,
            sampler,
            sampler_params,
        });
        Ok(())
    }

    /// The film by its plugin's constructor ([`crate::film::PLUGINS`]).
    fn film(&mut self, idx: usize) -> crate::Result<FilmDesc> {
        let g = self.g;
        let p = Props::new(&g.objs[idx]);
        let film = crate::film::PLUGINS.build(self, &p)?;
        p.finish(g)?;
        Ok(film)
    }

    /// A reconstruction filter by its plugin's constructor ([`crate::film::filter::PLUGINS`]);
    /// Mitsuba's filters with negative lobes are refused by name.
    pub(crate) fn rfilter(&mut self, idx: usize) -> crate::Result<Filter> {
        let g = self.g;
        let p = Props::new(&g.objs[idx]);
        crate::film::filter::refuse_negative_lobes(&p)?;
        let filter = crate::film::filter::PLUGINS.build(self, &p)?;
        p.finish(g)?;
        Ok(filter)
    }

    /// A sampler by its plugin's constructor ([`crate::sampler::PLUGINS`]): its name (the
    /// default sampler of `ptlab render`, `sampler::registry`, same names), sample count
    /// and parameters.
    fn sampler(&mut self, idx: usize) -> crate::Result<(String, u32, super::SceneSamplerParams)> {
        let g = self.g;
        let obj = &g.objs[idx];
        let p = Props::new(obj);
        let (spp, params) = crate::sampler::PLUGINS.build(self, &p)?;
        p.finish(g)?;
        Ok((obj.ty.clone(), spp, params))
    }
}
