//! The parsed object graph of a Mitsuba scene and typed, consumption-tracked access to an
//! object's properties.
//!
//! Mitsuba 3 collects each XML object's children into a `Properties` bag, hands it to the
//! plugin's constructor and afterwards fails on every property the plugin did not query
//! ("unreferenced property", `src/core/xml.cpp::instantiate_node`). [`Props`] does the
//! same: every getter marks what it read, and [`Props::finish`] turns whatever is left into
//! an error naming the parameter, its file and line, with an edit-distance suggestion drawn
//! from the names the plugin asked for.

use crate::error::Error;
use glam::{DMat4, DVec3};
use std::cell::RefCell;
use std::collections::HashMap;
use std::path::PathBuf;
use std::rc::Rc;

/// A place in a scene file.
#[derive(Clone, Debug)]
pub struct Loc {
    pub file: Rc<PathBuf>,
    pub line: usize,
}

impl Loc {
    pub fn err(&self, msg: impl Into<String>) -> Error {
        Error::parse(&*self.file, self.line, msg)
    }
}

/// The object classes (XML tags) ptlab knows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Class {
    Scene,
    Shape,
    Bsdf,
    Emitter,
    Sensor,
    Film,
    Sampler,
    RFilter,
    Integrator,
    Texture,
}

impl Class {
    pub fn from_tag(tag: &str) -> Option<Class> {
        Some(match tag {
            "scene" => Class::Scene,
            "shape" => Class::Shape,
            "bsdf" => Class::Bsdf,
            "emitter" => Class::Emitter,
            "sensor" => Class::Sensor,
            "film" => Class::Film,
            "sampler" => Class::Sampler,
            "rfilter" => Class::RFilter,
            "integrator" => Class::Integrator,
            "texture" => Class::Texture,
            _ => return None,
        })
    }
    pub fn tag(self) -> &'static str {
        match self {
            Class::Scene => "scene",
            Class::Shape => "shape",
            Class::Bsdf => "bsdf",
            Class::Emitter => "emitter",
            Class::Sensor => "sensor",
            Class::Film => "film",
            Class::Sampler => "sampler",
            Class::RFilter => "rfilter",
            Class::Integrator => "integrator",
            Class::Texture => "texture",
        }
    }
}

/// A property value as the XML parser produced it (numbers in double precision, like
/// Mitsuba's `Properties`).
#[derive(Clone, Debug)]
pub enum Value {
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Rgb(DVec3),
    /// A `<spectrum>` with one constant value (all that an RGB renderer can take).
    Spectrum(f64),
    Point(DVec3),
    Vector(DVec3),
    Transform(DMat4),
    /// A nested object: index into [`Graph::objs`].
    Object(usize),
    /// `<ref id="…">`: resolved against [`Graph::ids`] when the object is built.
    Ref(String),
}

impl Value {
    pub fn type_name(&self) -> &'static str {
        match self {
            Value::Bool(_) => "boolean",
            Value::Int(_) => "integer",
            Value::Float(_) => "float",
            Value::Str(_) => "string",
            Value::Rgb(_) => "rgb",
            Value::Spectrum(_) => "spectrum",
            Value::Point(_) => "point",
            Value::Vector(_) => "vector",
            Value::Transform(_) => "transform",
            Value::Object(_) => "nested object",
            Value::Ref(_) => "ref",
        }
    }
}

#[derive(Clone, Debug)]
pub struct Prop {
    pub name: String,
    pub value: Value,
    pub loc: Loc,
}

/// One XML object (`<shape type="obj" id="…">…</shape>`).
#[derive(Clone, Debug)]
pub struct Obj {
    pub class: Class,
    /// The plugin name (`type` attribute); `"scene"` for the root.
    pub ty: String,
    pub id: Option<String>,
    pub loc: Loc,
    /// In document order; names are unique (nested objects without a name get `_arg_N`).
    pub props: Vec<Prop>,
}

impl Obj {
    /// `bsdf "roughconductor"` — how messages name the plugin.
    pub fn what(&self) -> String {
        format!("{} \"{}\"", self.class.tag(), self.ty)
    }
}

/// How deeply a scene may nest: XML elements inside each other, and objects inside objects
/// through nested tags and `<ref>` chains. Mitsuba's scenes nest a handful of levels (a
/// shape holding a `twosided` holding a `roughplastic` holding a `bitmap` is four); the
/// limit is generous for real scenes and bounds every recursion of the loader, the plugin
/// builders and BSDF evaluation, so that no input can overflow the stack.
pub const MAX_NESTING: usize = 64;

/// Every object of a scene (includes expanded, `$variables` substituted).
#[derive(Clone, Debug, Default)]
pub struct Graph {
    pub objs: Vec<Obj>,
    /// `id` (and `<alias as>`) → object index.
    pub ids: std::collections::HashMap<String, usize>,
    pub root: usize,
}

impl Graph {
    /// The object a nested-object or reference property designates.
    pub fn resolve(&self, prop: &Prop) -> crate::Result<Option<usize>> {
        match &prop.value {
            Value::Object(i) => Ok(Some(*i)),
            Value::Ref(id) => match self.ids.get(id) {
                Some(&i) => Ok(Some(i)),
                None => {
                    let mut known: Vec<&str> = self.ids.keys().map(|s| s.as_str()).collect();
                    known.sort_unstable();
                    Err(prop.loc.err(format!(
                        "<ref id=\"{id}\">: no object has id \"{id}\"{}",
                        suggestion(id, known.iter().copied())
                    )))
                }
            },
            _ => Ok(None),
        }
    }
}

/// Objects with more properties than this get a name → index map in [`Props`]; below it a
/// scan is cheaper than building the map.
const INDEX_FROM: usize = 16;

impl Graph {
    /// Checks that no chain of nested objects and `<ref>`s is circular (Mitsuba: "circular
    /// reference detected") or deeper than [`MAX_NESTING`] objects below the root, so that
    /// instantiating the graph recursively is bounded. Iterative (an explicit stack), so a
    /// hostile graph cannot overflow the stack here either; linear in objects + properties.
    /// References to unknown ids are left for the builder to report.
    pub fn check_nesting(&self) -> crate::Result<()> {
        const UNSEEN: usize = 0;
        const ON_PATH: usize = usize::MAX;
        // 0: not visited; ON_PATH: on the current path; otherwise the object's height (1 for
        // an object without nested objects).
        let mut height = vec![UNSEEN; self.objs.len()];
        let child_of = |p: &Prop| match &p.value {
            Value::Object(i) => Some(*i),
            Value::Ref(id) => self.ids.get(id).copied(),
            _ => None,
        };
        for start in 0..self.objs.len() {
            if start == self.root || height[start] != UNSEEN {
                continue;
            }
            // (object, index of the next property to look at, tallest child so far)
            let mut stack: Vec<(usize, usize, usize)> = vec![(start, 0, 0)];
            height[start] = ON_PATH;
            while let Some(top) = stack.last_mut() {
                let (o, next, tallest) = *top;
                let Some(prop) = self.objs[o].props.get(next) else {
                    let h = tallest + 1;
                    if h > MAX_NESTING {
                        let obj = &self.objs[o];
                        return Err(obj.loc.err(format!(
                            "{}{} contains objects nested {h} levels deep (through nested tags or <ref>s), more than ptlab's limit of {MAX_NESTING}",
                            obj.what(),
                            obj.id.as_deref().map(|i| format!(" (id \"{i}\")")).unwrap_or_default()
                        )));
                    }
                    height[o] = h;
                    stack.pop();
                    if let Some(parent) = stack.last_mut() {
                        parent.2 = parent.2.max(h);
                    }
                    continue;
                };
                top.1 += 1;
                let Some(c) = child_of(prop) else { continue };
                match height[c] {
                    UNSEEN => {
                        height[c] = ON_PATH;
                        stack.push((c, 0, 0));
                    }
                    ON_PATH => {
                        let from = stack.iter().position(|&(s, _, _)| s == c).unwrap_or(0);
                        let name = |i: usize| {
                            self.objs[i]
                                .id
                                .clone()
                                .unwrap_or_else(|| self.objs[i].what())
                        };
                        let chain: Vec<String> = stack[from..]
                            .iter()
                            .map(|&(s, _, _)| name(s))
                            .chain(std::iter::once(name(c)))
                            .collect();
                        return Err(prop.loc.err(format!(
                            "circular reference detected: {}",
                            chain.join(" -> ")
                        )));
                    }
                    h => top.2 = top.2.max(h),
                }
            }
        }
        Ok(())
    }
}

/// Typed access to one object's properties with consumption tracking.
pub struct Props<'a> {
    pub obj: &'a Obj,
    used: RefCell<Vec<bool>>,
    asked: RefCell<Vec<&'static str>>,
    /// Name → index, for objects with many properties (a `<scene>` with one `_arg_N` per
    /// shape), so that every lookup stays O(1) and loading stays linear in the file size.
    index: Option<HashMap<&'a str, usize>>,
}

impl<'a> Props<'a> {
    pub fn new(obj: &'a Obj) -> Self {
        let index = (obj.props.len() > INDEX_FROM).then(|| {
            obj.props
                .iter()
                .enumerate()
                .map(|(i, p)| (p.name.as_str(), i))
                .collect()
        });
        Props {
            obj,
            used: RefCell::new(vec![false; obj.props.len()]),
            asked: RefCell::new(Vec::new()),
            index,
        }
    }

    /// The index of the property called `name`.
    fn position(&self, name: &str) -> Option<usize> {
        match &self.index {
            Some(m) => m.get(name).copied(),
            None => self.obj.props.iter().position(|p| p.name == name),
        }
    }

    pub fn what(&self) -> String {
        self.obj.what()
    }

    /// An error at the object's own line, prefixed with the plugin.
    pub fn err(&self, msg: impl std::fmt::Display) -> Error {
        self.obj.loc.err(format!("{}: {msg}", self.what()))
    }

    /// An error at a property's line, prefixed with the plugin.
    pub fn err_at(&self, prop: &Prop, msg: impl std::fmt::Display) -> Error {
        prop.loc.err(format!("{}: {msg}", self.what()))
    }

    fn note_asked(&self, name: &'static str) {
        let mut a = self.asked.borrow_mut();
        if !a.contains(&name) {
            a.push(name);
        }
    }

    /// Whether the property is present (does not consume it, like Mitsuba's
    /// `has_property`).
    pub fn has(&self, name: &'static str) -> bool {
        self.note_asked(name);
        self.position(name).is_some()
    }

    /// The property, consumed.
    pub fn get(&self, name: &'static str) -> Option<&'a Prop> {
        self.note_asked(name);
        let i = self.position(name)?;
        self.used.borrow_mut()[i] = true;
        Some(&self.obj.props[i])
    }

    fn wrong_type(&self, prop: &Prop, expected: &str) -> Error {
        self.err_at(
            prop,
            format!(
                "parameter \"{}\" must be {expected}, but a {} was given",
                prop.name,
                prop.value.type_name()
            ),
        )
    }

    /// A float (an integer is accepted, as Mitsuba's `Properties::get<float>` does).
    pub fn float(&self, name: &'static str) -> crate::Result<Option<f64>> {
        match self.get(name) {
            None => Ok(None),
            Some(p) => match p.value {
                Value::Float(v) => Ok(Some(v)),
                Value::Int(v) => Ok(Some(v as f64)),
                _ => Err(self.wrong_type(p, "a <float>")),
            },
        }
    }
    pub fn float_or(&self, name: &'static str, default: f64) -> crate::Result<f64> {
        Ok(self.float(name)?.unwrap_or(default))
    }

    pub fn int(&self, name: &'static str) -> crate::Result<Option<i64>> {
        match self.get(name) {
            None => Ok(None),
            Some(p) => match p.value {
                Value::Int(v) => Ok(Some(v)),
                _ => Err(self.wrong_type(p, "an <integer>")),
            },
        }
    }
    pub fn int_or(&self, name: &'static str, default: i64) -> crate::Result<i64> {
        Ok(self.int(name)?.unwrap_or(default))
    }

    pub fn bool_or(&self, name: &'static str, default: bool) -> crate::Result<bool> {
        match self.get(name) {
            None => Ok(default),
            Some(p) => match p.value {
                Value::Bool(v) => Ok(v),
                _ => Err(self.wrong_type(p, "a <boolean>")),
            },
        }
    }

    pub fn string(&self, name: &'static str) -> crate::Result<Option<(&'a str, &'a Prop)>> {
        match self.get(name) {
            None => Ok(None),
            Some(p) => match &p.value {
                Value::Str(s) => Ok(Some((s.as_str(), p))),
                _ => Err(self.wrong_type(p, "a <string>")),
            },
        }
    }

    /// A point or vector (both are 3-arrays in Mitsuba's `Properties`).
    pub fn point(&self, name: &'static str) -> crate::Result<Option<DVec3>> {
        match self.get(name) {
            None => Ok(None),
            Some(p) => match p.value {
                Value::Point(v) | Value::Vector(v) => Ok(Some(v)),
                _ => Err(self.wrong_type(p, "a <point>")),
            },
        }
    }

    pub fn transform(&self, name: &'static str) -> crate::Result<Option<DMat4>> {
        match self.get(name) {
            None => Ok(None),
            Some(p) => match p.value {
                Value::Transform(m) => Ok(Some(m)),
                _ => Err(self.wrong_type(p, "a <transform>")),
            },
        }
    }

    /// Nested objects and references, in document order; not consumed until
    /// [`Props::consume`].
    pub fn objects(&self) -> Vec<&'a Prop> {
        self.obj
            .props
            .iter()
            .filter(|p| matches!(p.value, Value::Object(_) | Value::Ref(_)))
            .collect()
    }

    /// Marks a property returned by [`Props::objects`] as used.
    pub fn consume(&self, prop: &Prop) {
        if let Some(i) = self.position(&prop.name) {
            self.used.borrow_mut()[i] = true;
        }
    }

    /// Fails on the first property (in document order) that the plugin did not read.
    pub fn finish(&self, graph: &Graph) -> crate::Result<()> {
        let used = self.used.borrow();
        let Some(i) = used.iter().position(|u| !u) else {
            return Ok(());
        };
        let p = &self.obj.props[i];
        match &p.value {
            Value::Object(_) | Value::Ref(_) => {
                let child = graph.resolve(p)?.map(|c| graph.objs[c].what());
                let child = child.unwrap_or_else(|| "object".into());
                let named = if p.name.starts_with("_arg_") {
                    String::new()
                } else {
                    format!(" (as parameter \"{}\")", p.name)
                };
                Err(self.err_at(
                    p,
                    format!(
                        "does not take a nested {child}{named}; ptlab does not support it here"
                    ),
                ))
            }
            _ => {
                let asked = self.asked.borrow();
                let hint = match suggestion_name(&p.name, asked.iter().copied()) {
                    Some(s) => format!(" (did you mean \"{s}\"?)"),
                    None if asked.is_empty() => " (it takes no parameters)".to_string(),
                    None => format!(" (supported: {})", asked.join(", ")),
                };
                Err(self.err_at(p, format!("unknown parameter \"{}\"{hint}", p.name)))
            }
        }
    }
}

/// Levenshtein distance (for "did you mean" hints).
pub fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut prev: Vec<usize> = (0..=b.len()).collect();
    let mut cur = vec![0; b.len() + 1];
    for (i, ca) in a.chars().enumerate() {
        cur[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev[j] + usize::from(ca != cb);
            cur[j + 1] = sub.min(prev[j + 1] + 1).min(cur[j] + 1);
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    prev[b.len()]
}

/// The closest candidate within a distance that still reads as a typo.
pub fn suggestion_name<'c>(
    word: &str,
    candidates: impl IntoIterator<Item = &'c str>,
) -> Option<&'c str> {
    let limit = (word.chars().count() / 3).max(2);
    candidates
        .into_iter()
        .map(|c| (edit_distance(word, c), c))
        .filter(|&(d, _)| d <= limit)
        .min_by_key(|&(d, _)| d)
        .map(|(_, c)| c)
}

/// `" (did you mean \"x\"?)"` or nothing.
pub fn suggestion<'c>(word: &str, candidates: impl IntoIterator<Item = &'c str>) -> String {
    match suggestion_name(word, candidates) {
        Some(s) => format!(" (did you mean \"{s}\"?)"),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distance_basics() {
        assert_eq!(edit_distance("alpha", "alpha"), 0);
        assert_eq!(edit_distance("alphaa", "alpha"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(
            suggestion_name("alphaa", ["alpha", "alpha_u", "eta"]),
            Some("alpha")
        );
        assert_eq!(suggestion_name("zzzzzz", ["alpha", "eta"]), None);
    }

    fn obj_with(props: Vec<(&str, Value)>) -> Obj {
        let loc = Loc {
            file: Rc::new(PathBuf::from("s.xml")),
            line: 3,
        };
        Obj {
            class: Class::Bsdf,
            ty: "roughconductor".into(),
            id: None,
            loc: loc.clone(),
            props: props
                .into_iter()
                .map(|(n, v)| Prop {
                    name: n.into(),
                    value: v,
                    loc: loc.clone(),
                })
                .collect(),
        }
    }

    #[test]
    fn unused_parameter_is_named_with_suggestion() {
        let obj = obj_with(vec![("alphaa", Value::Float(0.2))]);
        let p = Props::new(&obj);
        assert_eq!(p.float_or("alpha", 0.1).unwrap(), 0.1);
        let e = p.finish(&Graph::default()).unwrap_err().to_string();
        assert_eq!(
            e,
            "s.xml:3: bsdf \"roughconductor\": unknown parameter \"alphaa\" (did you mean \"alpha\"?)"
        );
    }

    #[test]
    fn wrong_type_is_an_error_and_int_is_a_float() {
        let obj = obj_with(vec![
            ("alpha", Value::Str("x".into())),
            ("n", Value::Int(3)),
        ]);
        let p = Props::new(&obj);
        let e = p.float("alpha").unwrap_err().to_string();
        assert!(
            e.contains("must be a <float>, but a string was given"),
            "{e}"
        );
        assert_eq!(p.float("n").unwrap(), Some(3.0));
        p.finish(&Graph::default()).unwrap();
    }
}
