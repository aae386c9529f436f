//! Mitsuba 3 XML scene files → [`SceneDesc`].
//!
//! Two phases, as in Mitsuba (`src/core/xml.cpp`): this module parses the XML — `<include>`,
//! `<default>` and `$name` substitution, `<alias>`, `<path>`, property tags, transform
//! composition, version upgrades — into a [`Graph`] of objects with their properties; then
//! [`super::plugins`] instantiates the objects with each plugin's parameters and defaults
//! (Mitsuba's `instantiate_node`), failing on anything unsupported or left unread.
//!
//! `<spectrum>` values become RGB at parse time exactly as Mitsuba's RGB variants convert
//! them where the plugin reads them (`super::spectrum`). Each file has its own resolver, as
//! in Mitsuba 3's parser: its folder in front of its includer's resolver; `<path>` prepends
//! to it (so an included file's `<path>` lasts until the end of that file), and objects are
//! instantiated under the root file's resolver.
//!
//! Differences from Mitsuba, all of them refusals rather than reinterpretations:
//! `<spectrum type=…>` plugins (`blackbody`, …), textured roughness or emission, and every
//! plugin outside the supported list are errors; files are never looked up in the working
//! directory (Mitsuba's resolver ends with it), so a scene loads the same wherever ptlab
//! runs.

use super::Fnv1a;
use super::SceneDesc;
use super::domains::{self, Domain};
use super::props::{Class, Graph, Loc, MAX_NESTING, Obj, Prop, Value, suggestion};
use super::spectrum::{Converted, Place, Spectrum};
use super::transform;
use crate::error::Error;
use glam::{DMat4, DVec3};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::rc::Rc;

/// Mitsuba's `MI_XML_INCLUDE_MAX_RECURSION`.
const MAX_INCLUDE_DEPTH: usize = 15;

/// Loads a Mitsuba 3 scene file. `defines` are Mitsuba's `-D name=value` overrides: they
/// take precedence over the file's `<default>` values.
pub fn load(path: &Path, defines: &[(String, String)]) -> crate::Result<SceneDesc> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let text = String::from_utf8(bytes)
        .map_err(|_| Error::format(path, "scene file is not valid UTF-8"))?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let canonical = path.canonicalize().unwrap_or_else(|_| path.to_path_buf());
    let mut desc = load_impl(&text, path.to_path_buf(), canonical, dir, defines)?;
    desc.source = Some(path.to_path_buf());
    Ok(desc)
}

/// Loads a scene from XML text; relative file names resolve against `base_dir`, and
/// messages name the document `<string>`.
pub fn load_str(
    xml: &str,
    base_dir: &Path,
    defines: &[(String, String)],
) -> crate::Result<SceneDesc> {
    let name = PathBuf::from("<string>");
    load_impl(
        xml,
        name.clone(),
        base_dir.join(&name),
        base_dir.to_path_buf(),
        defines,
    )
}

fn load_impl(
    text: &str,
    name: PathBuf,
    canonical: PathBuf,
    dir: PathBuf,
    defines: &[(String, String)],
) -> crate::Result<SceneDesc> {
    let mut hash = Fnv1a::default();
    for (k, v) in defines {
        hash_chunk(&mut hash, format!("-D {k}={v}").as_bytes());
    }
    hash_chunk(&mut hash, text.as_bytes());
    let mut p = Parser {
        graph: Graph::default(),
        params: Params::new(defines),
        hash,
        scene_dir: dir.clone(),
        resolvers: vec![vec![dir]],
        stack: vec![canonical],
    };
    p.graph.root = p.parse_root(text, Rc::new(name))?;
    p.graph.check_nesting()?;
    // Mitsuba instantiates every object (included files' too) under the root file's
    // resolver: its `<path>` folders, most recent first, then its own folder.
    let search = p.resolvers.swap_remove(0);
    super::plugins::build(&p.graph, search, &mut p.hash)
}

/// Adds one file's bytes to the content hash (length-prefixed, so boundaries count).
pub(crate) fn hash_chunk(h: &mut Fnv1a, bytes: &[u8]) {
    h.update(&(bytes.len() as u64).to_le_bytes());
    h.update(bytes);
}

struct Parser {
    graph: Graph,
    params: Params,
    hash: Fnv1a,
    scene_dir: PathBuf,
    /// One file resolver per file being parsed (the innermost last), as Mitsuba 3's parser
    /// keeps one per `ParserState` (`src/core/parser.cpp`): a file's resolver is its own
    /// folder prepended to its includer's resolver (as it stood at the `<include>`), and
    /// its `<path>` folders are prepended to it in turn. `<include>`, `<path>` and
    /// `<spectrum filename>` resolve through the current file's resolver: the first folder
    /// in which the name exists wins. A `<path>` in an included file therefore does not
    /// outlive that file.
    resolvers: Vec<Vec<PathBuf>>,
    /// Files being parsed (canonical), for cycle detection.
    stack: Vec<PathBuf>,
}

/// The byte offsets of a document's line breaks, built once per document so that a node's
/// line is a binary search (O(log lines)) rather than roxmltree's `text_pos_at`, which scans
/// the document from its start on every call and made loading quadratic in the file size.
struct LineIndex {
    newlines: Vec<usize>,
}

impl LineIndex {
    fn new(text: &str) -> LineIndex {
        LineIndex {
            newlines: text
                .bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i)
                .collect(),
        }
    }
    /// The 1-based line of byte offset `pos`, counted as roxmltree counts rows (one plus
    /// the number of `\n` before `pos`).
    fn line(&self, pos: usize) -> usize {
        1 + self.newlines.partition_point(|&n| n < pos)
    }
}

/// One XML document being parsed.
struct Src<'a> {
    lines: &'a LineIndex,
    file: Rc<PathBuf>,
    dir: PathBuf,
    /// The document declares a version < 2.0.0: apply Mitsuba's `upgrade_tree`.
    upgrade: bool,
}

impl Src<'_> {
    fn loc(&self, node: roxmltree::Node) -> Loc {
        Loc {
            file: self.file.clone(),
            line: self.lines.line(node.range().start),
        }
    }
}

/// An object whose children are being collected.
struct Building {
    class: Class,
    ty: String,
    props: Vec<Prop>,
    /// Property name → index into `props`, so that the duplicate check of [`Building::push`]
    /// is O(1): a `<scene>` with 100 000 unnamed shapes would otherwise compare every new
    /// `_arg_N` against all earlier ones.
    index: HashMap<String, usize>,
    args: usize,
}

impl Building {
    fn new(class: Class, ty: String) -> Building {
        Building {
            class,
            ty,
            props: Vec::new(),
            index: HashMap::new(),
            args: 0,
        }
    }

    fn push(&mut self, name: Option<String>, value: Value, loc: Loc) -> crate::Result<()> {
        let name = match name {
            Some(n) => n,
            None => {
                self.args += 1;
                format!("_arg_{}", self.args - 1)
            }
        };
        self.check_domain(&name, &value, &loc)?;
        if let Some(&prev) = self.index.get(&name) {
            return Err(loc.err(format!(
                "{} \"{}\": parameter \"{name}\" is specified twice (first at line {})",
                self.class.tag(),
                self.ty,
                self.props[prev].loc.line
            )));
        }
        self.index.insert(name.clone(), self.props.len());
        self.props.push(Prop { name, value, loc });
        Ok(())
    }
}

impl Building {
    /// Every number of a property against its domain ([`domains`]): named parameters
    /// against their physical range, points, vectors and transforms against finiteness in
    /// single precision.
    fn check_domain(&self, name: &str, value: &Value, loc: &Loc) -> crate::Result<()> {
        let (domain, values): (Domain, Vec<f64>) = match value {
            Value::Float(v) | Value::Spectrum(v) => {
                (domains::domain(self.class, &self.ty, name), vec![*v])
            }
            Value::Int(v) => (domains::domain(self.class, &self.ty, name), vec![*v as f64]),
            Value::Rgb(c) => (
                domains::domain(self.class, &self.ty, name),
                c.to_array().to_vec(),
            ),
            Value::Point(v) | Value::Vector(v) => (Domain::Finite, v.to_array().to_vec()),
            Value::Transform(m) => (Domain::Finite, m.to_cols_array().to_vec()),
            _ => return Ok(()),
        };
        let Some(&bad) = values.iter().find(|&&v| !domain.contains(v)) else {
            return Ok(());
        };
        let overflow = if bad.is_finite() && !(bad as f32).is_finite() {
            " (it overflows single precision, which ptlab renders in)"
        } else {
            ""
        };
        // Plain decimals where they are short (`-1`, `0.5`), exponents where not (`1e39`).
        let num = if bad != 0.0 && !(1e-5..1e16).contains(&bad.abs()) {
            format!("{bad:e}")
        } else {
            format!("{bad}")
        };
        let which = if values.len() > 1 {
            format!("has a component {num}")
        } else {
            format!("= {num}")
        };
        Err(loc.err(format!(
            "{} \"{}\": parameter {name} {which}{overflow}, outside its domain: expected {domain}",
            self.class.tag(),
            self.ty
        )))
    }
}

/// The `$name` parameters: `-D` values first, then `<default>`s in document order; the first
/// of a name wins (Mitsuba's `ParameterList`). Kept as a map plus the set of distinct name
/// lengths so that substitution costs O(attribute length × distinct lengths), independent of
/// how many parameters the document declares.
#[derive(Default)]
struct Params {
    /// In declaration order (for "did you mean" hints).
    list: Vec<(String, String)>,
    map: HashMap<String, usize>,
    /// Distinct name lengths in bytes, longest first.
    lengths: Vec<usize>,
}

impl Params {
    fn new(defines: &[(String, String)]) -> Params {
        let mut p = Params::default();
        for (k, v) in defines {
            p.declare(k, v);
        }
        p
    }

    /// Adds a parameter unless one of that name exists already (the first wins).
    fn declare(&mut self, name: &str, value: &str) {
        if self.map.contains_key(name) {
            return;
        }
        self.map.insert(name.to_string(), self.list.len());
        self.list.push((name.to_string(), value.to_string()));
        if let Err(at) = self.lengths.binary_search_by(|l| name.len().cmp(l)) {
            self.lengths.insert(at, name.len());
        }
    }

    /// Replaces every `$name` in `value`, the longest declared name matching at each `$`
    /// (Mitsuba replaces longer names first, which picks the same name). `Err` carries the
    /// offset of a `$` that no parameter matches. Substituted text is not scanned again.
    fn substitute(&self, value: &str) -> Result<String, usize> {
        let mut out = String::with_capacity(value.len());
        let mut rest = value;
        let mut offset = 0;
        while let Some(pos) = rest.find('$') {
            out.push_str(&rest[..pos]);
            let after = &rest[pos + 1..];
            let hit = self.lengths.iter().find_map(|&l| {
                let key = after.get(..l)?;
                self.map.get(key).map(|&i| (l, &self.list[i].1))
            });
            let Some((len, v)) = hit else {
                return Err(offset + pos);
            };
            out.push_str(v);
            rest = &after[len..];
            offset += pos + 1 + len;
        }
        out.push_str(rest);
        Ok(out)
    }
}

/// Attributes of one element after `$` substitution.
struct Attrs {
    list: Vec<(String, String)>,
}

impl Attrs {
    fn get(&self, name: &str) -> Option<&str> {
        self.list
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    /// Mitsuba's `check_attributes`: only `allowed` may appear, `required` must.
    fn check(
        &self,
        loc: &Loc,
        tag: &str,
        allowed: &[&str],
        required: &[&str],
    ) -> crate::Result<()> {
        for (k, _) in &self.list {
            if !allowed.contains(&k.as_str()) {
                return Err(loc.err(format!(
                    "unexpected attribute \"{k}\" in <{tag}>{}",
                    suggestion(k, allowed.iter().copied())
                )));
            }
        }
        for r in required {
            if self.get(r).is_none() {
                return Err(loc.err(format!("<{tag}> is missing the attribute \"{r}\"")));
            }
        }
        Ok(())
    }
    fn req(&self, name: &str) -> &str {
        self.get(name).unwrap_or("")
    }
}

const PROPERTY_TAGS: [&str; 10] = [
    "boolean",
    "integer",
    "float",
    "string",
    "point",
    "vector",
    "rgb",
    "spectrum",
    "transform",
    "ref",
];
const TRANSFORM_OPS: [&str; 5] = ["translate", "rotate", "scale", "matrix", "lookat"];
const OTHER_TAGS: [&str; 4] = ["include", "default", "alias", "path"];
const OBJECT_TAGS: [&str; 10] = [
    "scene",
    "shape",
    "bsdf",
    "emitter",
    "sensor",
    "film",
    "sampler",
    "rfilter",
    "integrator",
    "texture",
];
/// Mitsuba object tags that ptlab has no use for.
const UNSUPPORTED_OBJECT_TAGS: [&str; 3] = ["medium", "phase", "volume"];

/// Mitsuba 3's `upgrade_from_v1` (`src/core/parser.cpp`): `uoffset`/`voffset`/`uscale`/
/// `vscale` become `to_uv = scale(uscale, vscale, 1) · translate(uoffset, voffset, 0)`.
fn upgrade_uv_offsets(b: &mut Building, loc: &Loc) -> crate::Result<()> {
    let mut offset = DVec3::ZERO;
    let mut scale = DVec3::ONE;
    let mut found = false;
    for (name, slot) in [
        ("uoffset", &mut offset.x),
        ("voffset", &mut offset.y),
        ("uscale", &mut scale.x),
        ("vscale", &mut scale.y),
    ] {
        if let Some(i) = b.props.iter().position(|p| p.name == name) {
            let p = b.props.remove(i);
            *slot = match p.value {
                Value::Float(v) => v,
                Value::Int(v) => v as f64,
                other => {
                    return Err(p.loc.err(format!(
                        "version < 2.0 parameter \"{name}\" must be a <float>, got a {}",
                        other.type_name()
                    )));
                }
            };
            found = true;
        }
    }
    if found {
        let m = DMat4::from_scale(scale) * DMat4::from_translation(offset);
        b.push(Some("to_uv".into()), Value::Transform(m), loc.clone())?;
    }
    Ok(())
}

/// Mitsuba's version < 2 upgrade of parameter names: `camelCase` → `snake_case`
/// (`maxDepth` → `max_depth`, `sampleCount` → `sample_count`).
fn camel_to_snake(name: &str) -> String {
    let c: Vec<char> = name.chars().collect();
    let mut out = String::with_capacity(name.len() + 4);
    let mut i = 0;
    while i < c.len() {
        out.push(c[i]);
        if i + 1 < c.len() && c[i].is_ascii_lowercase() && c[i + 1].is_ascii_uppercase() {
            out.push('_');
            i += 1;
            while i < c.len() && c[i].is_ascii_uppercase() {
                out.push(c[i].to_ascii_lowercase());
                i += 1;
            }
            continue;
        }
        i += 1;
    }
    out
}

/// Mitsuba's `string::tokenize` with its default delimiters (commas and white space).
fn tokenize(s: &str) -> Vec<&str> {
    s.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .collect()
}

/// A number as C's `strtod` reads it (`1e-3`, `.5`, `5.`, `+2`, `inf`), surrounding white
/// space allowed, nothing else trailing (Mitsuba's `string::stof`).
pub(crate) fn parse_float(s: &str) -> Option<f64> {
    s.trim().parse::<f64>().ok()
}

fn parse_version(s: &str) -> Option<(u32, u32, u32)> {
    let parts: Vec<&str> = s.split(['.', ' ']).filter(|t| !t.is_empty()).collect();
    if parts.len() != 3 {
        return None;
    }
    Some((
        parts[0].parse().ok()?,
        parts[1].parse().ok()?,
        parts[2].parse().ok()?,
    ))
}

impl Parser {
    fn parse_doc<'i>(text: &'i str, file: &Path) -> crate::Result<roxmltree::Document<'i>> {
        let opts = roxmltree::ParsingOptions {
            allow_dtd: true,
            ..Default::default()
        };
        roxmltree::Document::parse_with_options(text, opts)
            .map_err(|e| Error::parse(file, e.pos().row as usize, format!("malformed XML: {e}")))
    }

    fn parse_root(&mut self, text: &str, file: Rc<PathBuf>) -> crate::Result<usize> {
        let doc = Self::parse_doc(text, &file)?;
        let lines = LineIndex::new(text);
        let root = doc.root_element();
        let mut src = Src {
            lines: &lines,
            file: file.clone(),
            dir: self.scene_dir.clone(),
            upgrade: false,
        };
        let loc = src.loc(root);
        if root.tag_name().name() != "scene" {
            return Err(loc.err(format!(
                "the root element must be <scene>, not <{}>",
                root.tag_name().name()
            )));
        }
        let Some(version) = root.attribute("version") else {
            return Err(loc.err("<scene> is missing the attribute \"version\""));
        };
        src.upgrade = self.check_version(&loc, version)?;
        let attrs = self.attrs(&src, root, &loc)?;
        attrs.check(&loc, "scene", &[], &[])?;
        let mut b = Building::new(Class::Scene, "scene".into());
        for ch in root.children() {
            self.child(&src, ch, &mut b, 1)?;
        }
        self.finish_object(b, None, loc)
    }

    /// Validates a `version` attribute; `true` when the document needs the pre-2.0 upgrade.
    fn check_version(&self, loc: &Loc, v: &str) -> crate::Result<bool> {
        match parse_version(v) {
            Some((major, _, _)) => Ok(major < 2),
            None => Err(loc.err(format!(
                "could not parse version number \"{v}\" (expected major.minor.patch)"
            ))),
        }
    }

    /// The element's attributes with `$name` replaced (Mitsuba replaces longer names first
    /// and fails on any `$` left over).
    fn attrs(&self, src: &Src, node: roxmltree::Node, loc: &Loc) -> crate::Result<Attrs> {
        let mut list = Vec::new();
        let tag = node.tag_name().name();
        for a in node.attributes() {
            let mut value = a.value().to_string();
            if value.contains('$') {
                value = self.params.substitute(&value).map_err(|pos| {
                    let var: String = value[pos + 1..]
                        .chars()
                        .take_while(|c| c.is_alphanumeric() || *c == '_')
                        .collect();
                    let known = self.params.list.iter().map(|p| p.0.as_str());
                    loc.err(format!(
                        "undefined parameter \"${var}\" in attribute {}=\"{}\"{} \
                         (declare it with <default name=\"{var}\" value=\"…\"/> or pass -D {var}=…)",
                        a.name(),
                        a.value(),
                        suggestion(&var, known)
                    ))
                })?;
            }
            let mut name = a.name().to_string();
            if src.upgrade && name == "name" && tag != "default" {
                value = camel_to_snake(&value);
            }
            if name == "version" {
                // Validated, then dropped (Mitsuba removes it after `upgrade_tree`); the
                // root's presence check and upgrade decision happen before.
                self.check_version(loc, &value)?;
                continue;
            }
            name.shrink_to_fit();
            list.push((name, value));
        }
        Ok(Attrs { list })
    }

    fn finish_object(&mut self, b: Building, id: Option<String>, loc: Loc) -> crate::Result<usize> {
        let idx = self.graph.objs.len();
        if let Some(id) = &id {
            if let Some(&prev) = self.graph.ids.get(id) {
                let p = &self.graph.objs[prev].loc;
                return Err(loc.err(format!(
                    "duplicate id \"{id}\" (first used at {}:{})",
                    p.file.display(),
                    p.line
                )));
            }
            self.graph.ids.insert(id.clone(), idx);
        }
        self.graph.objs.push(Obj {
            class: b.class,
            ty: b.ty,
            id,
            loc,
            props: b.props,
        });
        Ok(idx)
    }

    /// One child node of an object.
    fn child(
        &mut self,
        src: &Src,
        node: roxmltree::Node,
        parent: &mut Building,
        depth: usize,
    ) -> crate::Result<()> {
        if node.is_comment() || node.is_pi() {
            return Ok(());
        }
        if node.is_text() {
            if node.text().is_some_and(|t| !t.trim().is_empty()) {
                return Err(src.loc(node).err(format!(
                    "unexpected text \"{}\" inside <{}>",
                    node.text().unwrap_or("").trim(),
                    parent.class.tag()
                )));
            }
            return Ok(());
        }
        if !node.is_element() {
            return Ok(());
        }
        let loc = src.loc(node);
        if depth > MAX_NESTING {
            // Checked before descending, so the parser's own recursion is bounded too.
            return Err(loc.err(format!(
                "<{}> is nested {depth} elements deep, more than ptlab's limit of {MAX_NESTING}",
                node.tag_name().name()
            )));
        }
        let mut tag = node.tag_name().name().to_string();
        if src.upgrade && tag == "lookAt" {
            tag = "lookat".into();
        }
        let attrs = self.attrs(src, node, &loc)?;
        let tag = tag.as_str();

        if let Some(class) = Class::from_tag(tag) {
            if class == Class::Scene {
                return Err(loc.err("<scene> can only be the root element"));
            }
            attrs.check(&loc, tag, &["type", "id", "name"], &["type"])?;
            let id = attrs.get("id").map(str::to_string);
            if let Some(id) = &id
                && id.starts_with('_')
            {
                return Err(loc.err(format!(
                    "invalid id \"{id}\": leading underscores are reserved"
                )));
            }
            let mut b = Building::new(class, attrs.req("type").to_string());
            for ch in node.children() {
                self.child(src, ch, &mut b, depth + 1)?;
            }
            if src.upgrade {
                upgrade_uv_offsets(&mut b, &loc)?;
            }
            let idx = self.finish_object(b, id, loc.clone())?;
            let name = self.prop_name(src, &attrs, parent, &loc, true)?;
            return parent.push(name, Value::Object(idx), loc);
        }
        if UNSUPPORTED_OBJECT_TAGS.contains(&tag)
            || (tag == "spectrum" && attrs.get("type").is_some())
        {
            return Err(loc.err(format!(
                "<{tag}{}> is not supported by ptlab",
                attrs
                    .get("type")
                    .map(|t| format!(" type=\"{t}\""))
                    .unwrap_or_default()
            )));
        }
        if TRANSFORM_OPS.contains(&tag) {
            return Err(loc.err(format!("<{tag}> can only occur inside a <transform>")));
        }
        let within_emitter = parent.class == Class::Emitter;
        match tag {
            "include" => self.include(&attrs, &loc, parent, depth),
            "default" => {
                attrs.check(&loc, tag, &["name", "value"], &["name", "value"])?;
                let name = attrs.req("name");
                if name.is_empty() {
                    return Err(loc.err("<default>: the name must not be empty"));
                }
                self.params.declare(name, attrs.req("value"));
                Ok(())
            }
            "alias" => {
                attrs.check(&loc, tag, &["id", "as"], &["id", "as"])?;
                let (id, alias) = (attrs.req("id"), attrs.req("as"));
                let Some(&target) = self.graph.ids.get(id) else {
                    return Err(loc.err(format!("<alias>: referenced id \"{id}\" not found")));
                };
                if self.graph.ids.contains_key(alias) {
                    return Err(loc.err(format!("<alias>: duplicate id \"{alias}\"")));
                }
                self.graph.ids.insert(alias.to_string(), target);
                Ok(())
            }
            "path" => {
                attrs.check(&loc, tag, &["value"], &["value"])?;
                if depth != 1 {
                    return Err(loc.err("<path> can only be a child of the root <scene>"));
                }
                let v = Path::new(attrs.req("value"));
                let dir = self.resolve(v, Path::is_dir).map_err(|tried| {
                    loc.err(format!(
                        "<path>: folder \"{}\" not found (looked for {tried})",
                        v.display()
                    ))
                })?;
                self.resolvers
                    .last_mut()
                    .expect("a file is being parsed")
                    .insert(0, dir);
                Ok(())
            }
            "ref" => {
                attrs.check(&loc, tag, &["id", "name"], &["id"])?;
                let name = self.prop_name(src, &attrs, parent, &loc, true)?;
                parent.push(name, Value::Ref(attrs.req("id").to_string()), loc)
            }
            "transform" => {
                attrs.check(&loc, tag, &["name"], &["name"])?;
                let m = self.transform(src, node)?;
                let name = self.prop_name(src, &attrs, parent, &loc, false)?;
                parent.push(name, Value::Transform(m), loc)
            }
            _ if PROPERTY_TAGS.contains(&tag) => {
                let value = self.property(tag, &attrs, &loc, within_emitter)?;
                let name = self.prop_name(src, &attrs, parent, &loc, false)?;
                parent.push(name, value, loc)
            }
            _ => {
                let all = OBJECT_TAGS
                    .iter()
                    .chain(PROPERTY_TAGS.iter())
                    .chain(OTHER_TAGS.iter())
                    .copied();
                Err(loc.err(format!("unexpected tag <{tag}>{}", suggestion(tag, all))))
            }
        }
    }

    /// The property name of a child: given, or `_arg_N` for unnamed objects/refs.
    fn prop_name(
        &self,
        src: &Src,
        attrs: &Attrs,
        parent: &Building,
        loc: &Loc,
        may_be_unnamed: bool,
    ) -> crate::Result<Option<String>> {
        match attrs.get("name") {
            None if may_be_unnamed => Ok(None),
            None => Err(loc.err("missing attribute \"name\"")),
            Some(n) if n.starts_with('_') => Err(loc.err(format!(
                "invalid parameter name \"{n}\": leading underscores are reserved"
            ))),
            Some(n) => {
                let mut n = n.to_string();
                if src.upgrade
                    && n == "diffuse_reflectance"
                    && parent.class == Class::Bsdf
                    && parent.ty == "diffuse"
                {
                    n = "reflectance".into();
                }
                Ok(Some(n))
            }
        }
    }

    fn include(
        &mut self,
        attrs: &Attrs,
        loc: &Loc,
        parent: &mut Building,
        depth: usize,
    ) -> crate::Result<()> {
        attrs.check(loc, "include", &["filename"], &["filename"])?;
        let rel = Path::new(attrs.req("filename"));
        let path = self.resolve(rel, Path::is_file).map_err(|tried| {
            loc.err(format!(
                "<include>: file \"{}\" not found (looked for {tried})",
                rel.display()
            ))
        })?;
        let canonical = path.canonicalize().unwrap_or_else(|_| path.clone());
        if self.stack.contains(&canonical) {
            let chain: Vec<String> = self
                .stack
                .iter()
                .chain(std::iter::once(&canonical))
                .map(|p| {
                    p.file_name()
                        .map(|f| f.to_string_lossy().into_owned())
                        .unwrap_or_default()
                })
                .collect();
            return Err(loc.err(format!(
                "cyclic <include> of \"{}\" ({})",
                path.display(),
                chain.join(" → ")
            )));
        }
        if self.stack.len() > MAX_INCLUDE_DEPTH {
            return Err(loc.err(format!("<include> nesting deeper than {MAX_INCLUDE_DEPTH}")));
        }
        let bytes = std::fs::read(&path).map_err(|e| {
            loc.err(format!(
                "<include>: cannot read \"{}\": {e}",
                path.display()
            ))
        })?;
        hash_chunk(&mut self.hash, &bytes);
        let text = String::from_utf8(bytes)
            .map_err(|_| loc.err(format!("<include>: \"{}\" is not UTF-8", path.display())))?;
        // Errors inside the included file keep their own file:line and are prefixed with
        // the <include> that led there (Mitsuba wraps them the same way).
        let within =
            |e: Error| loc.err(format!("in <include filename=\"{}\">: {e}", rel.display()));
        let doc = Self::parse_doc(&text, &path).map_err(within)?;
        let lines = LineIndex::new(&text);
        let mut inner = Src {
            lines: &lines,
            file: Rc::new(path.clone()),
            dir: path.parent().map(Path::to_path_buf).unwrap_or_default(),
            upgrade: false,
        };
        let root = doc.root_element();
        let root_loc = inner.loc(root);
        if let Some(v) = root.attribute("version") {
            inner.upgrade = self.check_version(&root_loc, v).map_err(within)?;
        }
        self.stack.push(canonical);
        let mut resolver = self.resolvers.last().cloned().unwrap_or_default();
        resolver.insert(0, inner.dir.clone());
        self.resolvers.push(resolver);
        let result = if root.tag_name().name() == "scene" {
            root.children()
                .try_for_each(|ch| self.child(&inner, ch, parent, depth))
        } else {
            self.child(&inner, root, parent, depth)
        };
        self.resolvers.pop();
        self.stack.pop();
        result.map_err(within)
    }

    /// Mitsuba's `FileResolver::resolve` through the current file's resolver: an absolute
    /// name as is, a relative one in the first folder where `exists` holds. Unlike Mitsuba,
    /// never the working directory (a scene loads the same wherever ptlab runs); on failure
    /// the places tried, for the message.
    fn resolve(&self, rel: &Path, exists: fn(&Path) -> bool) -> Result<PathBuf, String> {
        let candidates: Vec<PathBuf> = if rel.is_absolute() {
            vec![rel.to_path_buf()]
        } else {
            let mut seen = std::collections::HashSet::new();
            self.resolvers
                .last()
                .map(|r| r.as_slice())
                .unwrap_or_default()
                .iter()
                .map(|d| d.join(rel))
                .filter(|c| seen.insert(c.clone()))
                .collect()
        };
        match candidates.iter().find(|c| exists(c)) {
            Some(c) => Ok(c.clone()),
            None => Err(candidates
                .iter()
                .map(|c| format!("\"{}\"", c.display()))
                .collect::<Vec<_>>()
                .join(", ")),
        }
    }

    /// A property tag's value.
    fn property(
        &self,
        tag: &str,
        a: &Attrs,
        loc: &Loc,
        within_emitter: bool,
    ) -> crate::Result<Value> {
        let name = a.get("name").unwrap_or("");
        let bad = |what: &str, text: &str| {
            loc.err(format!(
                "<{tag} name=\"{name}\">: could not parse {what} \"{text}\""
            ))
        };
        let float = |t: &str, what: &str| parse_float(t).ok_or_else(|| bad(what, t));
        Ok(match tag {
            "string" => {
                a.check(loc, tag, &["name", "value"], &["name", "value"])?;
                Value::Str(a.req("value").to_string())
            }
            "float" => {
                a.check(loc, tag, &["name", "value"], &["name", "value"])?;
                Value::Float(float(a.req("value"), "floating-point value")?)
            }
            "integer" => {
                a.check(loc, tag, &["name", "value"], &["name", "value"])?;
                let t = a.req("value");
                Value::Int(t.trim().parse().map_err(|_| bad("integer value", t))?)
            }
            "boolean" => {
                a.check(loc, tag, &["name", "value"], &["name", "value"])?;
                match a.req("value").to_ascii_lowercase().as_str() {
                    "true" => Value::Bool(true),
                    "false" => Value::Bool(false),
                    _ => {
                        return Err(loc.err(format!(
                            "<boolean name=\"{name}\">: value \"{}\" must be \"true\" or \"false\"",
                            a.req("value")
                        )));
                    }
                }
            }
            "point" | "vector" => {
                a.check(loc, tag, &["name", "value", "x", "y", "z"], &["name"])?;
                let v = self.xyz(a, loc, tag, 0.0)?;
                if tag == "point" {
                    Value::Point(v)
                } else {
                    Value::Vector(v)
                }
            }
            "rgb" => {
                a.check(loc, tag, &["name", "value"], &["name", "value"])?;
                let toks = tokenize(a.req("value"));
                let c = match toks.as_slice() {
                    [x] => DVec3::splat(float(x, "RGB value")?),
                    [x, y, z] => DVec3::new(
                        float(x, "RGB value")?,
                        float(y, "RGB value")?,
                        float(z, "RGB value")?,
                    ),
                    _ => {
                        return Err(loc.err(format!(
                            "<rgb name=\"{name}\"> needs one or three values, got \"{}\"",
                            a.req("value")
                        )));
                    }
                };
                // Mitsuba's `srgb` texture: reflectances must lie in [0, 1]; emitters
                // (`srgb_d65`) and the unbounded IOR parameters are exempt.
                let unbounded = ["eta", "k", "int_ior", "ext_ior"].contains(&name);
                if !within_emitter && !unbounded && (c.min_element() < 0.0 || c.max_element() > 1.0)
                {
                    return Err(loc.err(format!(
                        "<rgb name=\"{name}\">: invalid RGB reflectance value \"{}\", must be in the range [0, 1]",
                        a.req("value")
                    )));
                }
                Value::Rgb(c)
            }
            "spectrum" => {
                a.check(loc, tag, &["name", "value", "filename"], &["name"])?;
                let spectrum = match (a.get("value"), a.get("filename")) {
                    (Some(v), None) => Spectrum::parse(v)
                        .map_err(|e| loc.err(format!("<spectrum name=\"{name}\">: {e}")))?,
                    (None, Some(f)) => {
                        let path = self.resolve(Path::new(f), Path::is_file).map_err(|tried| {
                            loc.err(format!(
                                "<spectrum name=\"{name}\">: file \"{f}\" not found (looked for {tried})"
                            ))
                        })?;
                        Spectrum::read_spd(&path).map_err(|e| {
                            loc.err(format!("<spectrum name=\"{name}\" filename=\"{f}\">: {e}"))
                        })?
                    }
                    _ => {
                        return Err(loc.err(format!(
                            "<spectrum name=\"{name}\"> needs either a \"value\" or a \"filename\" attribute (but not both)"
                        )));
                    }
                };
                // Mitsuba converts when the plugin reads the texture; where it is read
                // decides how (`scene::spectrum`). Emitter parameters are read as emissive
                // textures, conductors' `eta`/`k` as unbounded ones.
                let place = if within_emitter {
                    Place::Emitter
                } else if ["eta", "k"].contains(&name) {
                    Place::Unbounded
                } else {
                    Place::Reflectance
                };
                match spectrum.convert(place).0 {
                    Converted::Uniform(v) => Value::Spectrum(v),
                    Converted::Rgb(c) => Value::Rgb(c),
                }
            }
            _ => unreachable!("not a property tag: {tag}"),
        })
    }

    /// `value="x, y, z"` (or one value for all three) or `x`/`y`/`z` attributes.
    fn xyz(&self, a: &Attrs, loc: &Loc, tag: &str, default: f64) -> crate::Result<DVec3> {
        let bad = |t: &str| {
            loc.err(format!(
                "<{tag}>: could not parse floating-point value \"{t}\""
            ))
        };
        let f = |t: &str| parse_float(t).ok_or_else(|| bad(t));
        if let Some(v) = a.get("value") {
            if a.get("x").is_some() || a.get("y").is_some() || a.get("z").is_some() {
                return Err(loc.err(format!(
                    "<{tag}>: can't mix the \"value\" and \"x\"/\"y\"/\"z\" attributes"
                )));
            }
            return match tokenize(v).as_slice() {
                [x] => Ok(DVec3::splat(f(x)?)),
                [x, y, z] => Ok(DVec3::new(f(x)?, f(y)?, f(z)?)),
                _ => Err(loc.err(format!(
                    "<{tag}>: the \"value\" attribute must have exactly 1 or 3 elements, got \"{v}\""
                ))),
            };
        }
        let c = |k: &str| match a.get(k) {
            Some(t) if !t.trim().is_empty() => f(t),
            _ => Ok(default),
        };
        Ok(DVec3::new(c("x")?, c("y")?, c("z")?))
    }

    /// `<transform>`: each operation left-multiplies (`T = op · T`).
    fn transform(&self, src: &Src, node: roxmltree::Node) -> crate::Result<DMat4> {
        let mut t = DMat4::IDENTITY;
        for ch in node.children() {
            if ch.is_comment() || ch.is_pi() {
                continue;
            }
            if ch.is_text() {
                if ch.text().is_some_and(|s| !s.trim().is_empty()) {
                    return Err(src.loc(ch).err("unexpected text inside <transform>"));
                }
                continue;
            }
            if !ch.is_element() {
                continue;
            }
            let loc = src.loc(ch);
            let a = self.attrs(src, ch, &loc)?;
            let mut tag = ch.tag_name().name();
            if src.upgrade && tag == "lookAt" {
                tag = "lookat";
            }
            let f = |t: &str| {
                parse_float(t).ok_or_else(|| {
                    loc.err(format!(
                        "<{tag}>: could not parse floating-point value \"{t}\""
                    ))
                })
            };
            let op = match tag {
                "translate" => {
                    a.check(&loc, tag, &["x", "y", "z", "value"], &[])?;
                    transform::translate(self.xyz(&a, &loc, tag, 0.0)?)
                }
                "scale" => {
                    a.check(&loc, tag, &["x", "y", "z", "value"], &[])?;
                    transform::scale(self.xyz(&a, &loc, tag, 1.0)?)
                }
                "rotate" => {
                    a.check(&loc, tag, &["x", "y", "z", "value", "angle"], &["angle"])?;
                    let axis = self.xyz(&a, &loc, tag, 0.0)?;
                    let angle = f(a.req("angle"))?;
                    transform::rotate(axis, angle)
                        .ok_or_else(|| loc.err("<rotate>: the rotation axis is zero"))?
                }
                "matrix" => {
                    a.check(&loc, tag, &["value"], &["value"])?;
                    let toks = tokenize(a.req("value"));
                    let vals: Vec<f64> = toks.iter().map(|t| f(t)).collect::<crate::Result<_>>()?;
                    match vals.len() {
                        16 => transform::from_row_major_4x4(vals.as_slice().try_into().unwrap()),
                        9 => transform::from_row_major_3x3(vals.as_slice().try_into().unwrap()),
                        n => {
                            return Err(
                                loc.err(format!("<matrix>: expected 16 or 9 values, got {n}"))
                            );
                        }
                    }
                }
                "lookat" => {
                    a.check(
                        &loc,
                        tag,
                        &["origin", "target", "up"],
                        &["origin", "target"],
                    )?;
                    let v3 = |k: &str| -> crate::Result<DVec3> {
                        let s = a.get(k).unwrap_or("0, 0, 0");
                        match tokenize(s).as_slice() {
                            [x, y, z] => Ok(DVec3::new(f(x)?, f(y)?, f(z)?)),
                            _ => Err(loc.err(format!(
                                "<lookat>: \"{k}\" must have exactly 3 elements, got \"{s}\""
                            ))),
                        }
                    };
                    transform::look_at(v3("origin")?, v3("target")?, v3("up")?).ok_or_else(|| {
                        loc.err("<lookat>: invalid lookat transformation (target equals origin, or up is parallel to the view direction)")
                    })?
                }
                _ => {
                    return Err(loc.err(format!(
                        "<transform> can only contain transform operations ({}), not <{tag}>",
                        TRANSFORM_OPS.join(", ")
                    )));
                }
            };
            t = op * t;
        }
        Ok(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camel_case_upgrade_matches_mitsuba() {
        assert_eq!(camel_to_snake("maxDepth"), "max_depth");
        assert_eq!(camel_to_snake("sampleCount"), "sample_count");
        assert_eq!(camel_to_snake("toWorld"), "to_world");
        assert_eq!(camel_to_snake("intIOR"), "int_ior");
        assert_eq!(camel_to_snake("fov"), "fov");
    }

    #[test]
    fn numbers_parse_like_c() {
        for (s, v) in [
            ("1e-3", 1e-3),
            (".5", 0.5),
            ("5.", 5.0),
            (" +2 ", 2.0),
            ("-0.25", -0.25),
        ] {
            assert_eq!(parse_float(s), Some(v), "{s}");
        }
        assert_eq!(parse_float("1.0x"), None);
        assert_eq!(parse_float(""), None);
        assert_eq!(tokenize("1, 2,3  4"), vec!["1", "2", "3", "4"]);
        assert_eq!(parse_version("3.0.0"), Some((3, 0, 0)));
        assert_eq!(parse_version("2.1"), None);
    }

    /// The line index gives roxmltree's row for every node start (its `text_pos_at` is the
    /// independent reference), CRLF and blank lines included.
    #[test]
    fn line_index_matches_roxmltree_rows() {
        let text = "<scene version=\"3.0.0\">\r\n\n  <a/><b/>\n<!-- c -->\n\n\n<c>\n</c></scene>";
        let doc = roxmltree::Document::parse(text).unwrap();
        let lines = LineIndex::new(text);
        for node in doc.descendants() {
            let pos = node.range().start;
            assert_eq!(
                lines.line(pos),
                doc.text_pos_at(pos).row as usize,
                "{node:?}"
            );
        }
        assert_eq!(lines.line(text.len()), 1 + text.matches('\n').count());
    }

    /// `$name` takes the longest declared name, the first declaration of a name wins, and a
    /// `$` that no name matches is reported at its offset.
    #[test]
    fn substitution_takes_longest_name_and_first_declaration() {
        let mut p = Params::new(&[("a".into(), "1".into())]);
        p.declare("ab", "2");
        p.declare("a", "ignored");
        p.declare("abc_d", "3");
        assert_eq!(p.substitute("$a").unwrap(), "1");
        assert_eq!(p.substitute("$ab").unwrap(), "2");
        assert_eq!(p.substitute("$abx, $abc_d$a").unwrap(), "2x, 31");
        assert_eq!(p.substitute("x$").unwrap_err(), 1);
        assert_eq!(p.substitute("$a $zz").unwrap_err(), 3);
        assert_eq!(p.substitute("é$ab").unwrap(), "é2");
    }

    fn nested_masks(depth: usize) -> String {
        format!(
            "<scene version=\"3.0.0\"><shape type=\"sphere\">{}<bsdf type=\"diffuse\"/>{}</shape></scene>",
            "<bsdf type=\"mask\">".repeat(depth),
            "</bsdf>".repeat(depth)
        )
    }

    fn load_err(xml: &str) -> String {
        load_str(xml, Path::new("."), &[]).unwrap_err().to_string()
    }

    /// Element nesting is refused past the limit with the element's line and the limit named
    /// (not a stack overflow, however deep), and accepted up to it.
    #[test]
    fn element_nesting_is_bounded() {
        // 63 masks + diffuse = 64 levels below <shape> (depth 1): the diffuse is at 65.
        let e = load_err(&nested_masks(63));
        assert!(
            e.contains("nested 65 elements deep, more than ptlab's limit of 64"),
            "{e}"
        );
        assert!(e.starts_with("<string>:1:"), "{e}");
        let e = load_err(&nested_masks(100_000));
        assert!(e.contains("limit of 64"), "{e}");
        // 62 masks: deepest element at 64, accepted by the nesting check (the scene then
        // fails only for want of a sensor).
        let e = load_err(&nested_masks(62));
        assert!(e.contains("has no <sensor>"), "{e}");
    }

    /// `<ref>` chains count towards the limit, and circular references are an error naming
    /// the cycle, as in Mitsuba.
    #[test]
    fn ref_chains_and_cycles_are_bounded() {
        let chain = |n: usize| {
            let mut x =
                String::from("<scene version=\"3.0.0\">\n<bsdf type=\"diffuse\" id=\"m0\"/>\n");
            for i in 1..n {
                x += &format!(
                    "<bsdf type=\"mask\" id=\"m{i}\"><ref id=\"m{}\"/></bsdf>\n",
                    i - 1
                );
            }
            x + "</scene>"
        };
        let e = load_err(&chain(65));
        assert!(
            e.starts_with("<string>:66: bsdf \"mask\" (id \"m64\")"),
            "{e}"
        );
        assert!(e.contains("65 levels deep"), "{e}");
        assert!(load_err(&chain(64)).contains("has no <sensor>"));
        let e = load_err(
            "<scene version=\"3.0.0\">\n<bsdf type=\"mask\" id=\"a\">\n<ref id=\"a\"/></bsdf></scene>",
        );
        assert!(
            e.starts_with("<string>:3: circular reference detected: a -> a"),
            "{e}"
        );
    }
}
