//! Results to Python objects through serde: one converter for every result struct, so
//! a field added to a core result struct reaches Python without a binding edit.
//!
//! The serde data model maps to Python as follows:
//! - bool, integers, floats, strings, unit enum variants (their serde name): Python
//!   scalars; `None` and `()` become None, `Some(x)` becomes x.
//! - a struct or a map: a dict, in field order.
//! - a fixed-size array or a tuple (`[f64; 2]`): a tuple, except inside a numeric
//!   sequence, where it is flattened.
//! - a sequence (`Vec`, slice) of numbers, bools or fixed-size arrays of them: one flat
//!   1-D NumPy array in row-major order (`Vec<[f64; 2]>` of n points: 2n floats, the
//!   Python side reshapes): f64 to float64, unsigned to uint32 (uint64 if a value does
//!   not fit), signed to int64, bool to uint8.
//! - a sequence of structs (records): a dict of columns, each field's values across the
//!   records converted as a sequence (a column of numbers is one array, a column of
//!   sequences a list of arrays, a column of optional values always a list).
//! - any other sequence (strings, optional values, sequences): a list.
//! - an empty sequence, whose element type serde does not tell: an empty float64 array.
//!
//! [`convert`] builds a [`Node`] tree without the GIL, growing its arrays fallibly (an
//! `OutOfMemory`, raised as `MemoryError`, rather than an abort), then makes the Python
//! objects; the arrays move into NumPy without a copy.

use std::fmt;

use numpy::PyArray1;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use serde::ser::{self, Impossible, Serialize};

use pericem_core::error::PericemError;
use pericem_core::memory;

const WHAT: &str = "an output array";

/// `v` as a Python object (see the module documentation); the tree is built without
/// the GIL.
pub(crate) fn convert<'py, T: Serialize + Sync + ?Sized>(py: Python<'py>, v: &T) -> PyResult<Bound<'py, PyAny>> {
    let tree = py.detach(|| v.serialize(TreeSer));
    match tree {
        Ok(node) => node.into_py(py),
        Err(Error::Core(e)) => Err(crate::to_py(e)),
        Err(e) => Err(PyRuntimeError::new_err(format!(
            "cannot convert a result to Python: {e}"
        ))),
    }
}

/// A converted value, before it becomes a Python object.
pub(crate) enum Node {
    None,
    Bool(bool),
    UInt(u64),
    Int(i64),
    Float(f64),
    Str(String),
    /// `Some(x)`: becomes x; makes a column of such values a list.
    Some(Box<Node>),
    Tuple(Vec<Node>),
    List(Vec<Node>),
    Dict(Vec<(String, Node)>),
    Array(Numbers),
}

/// The values of a numeric sequence, flattened.
pub(crate) enum Numbers {
    F64(Vec<f64>),
    U32(Vec<u32>),
    U64(Vec<u64>),
    I64(Vec<i64>),
    Bool(Vec<u8>),
}

impl Node {
    fn into_py(self, py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
        let all = |v: Vec<Node>| v.into_iter().map(|n| n.into_py(py)).collect::<PyResult<Vec<_>>>();
        Ok(match self {
            Node::None => py.None().into_bound(py),
            Node::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
            Node::UInt(u) => u.into_pyobject(py)?.into_any(),
            Node::Int(i) => i.into_pyobject(py)?.into_any(),
            Node::Float(f) => f.into_pyobject(py)?.into_any(),
            Node::Str(s) => s.into_pyobject(py)?.into_any(),
            Node::Some(n) => n.into_py(py)?,
            Node::Tuple(v) => PyTuple::new(py, all(v)?)?.into_any(),
            Node::List(v) => PyList::new(py, all(v)?)?.into_any(),
            Node::Dict(kv) => {
                let d = PyDict::new(py);
                for (k, v) in kv {
                    d.set_item(k, v.into_py(py)?)?;
                }
                d.into_any()
            }
            Node::Array(Numbers::F64(v)) => PyArray1::from_vec(py, v).into_any(),
            Node::Array(Numbers::U32(v)) => PyArray1::from_vec(py, v).into_any(),
            Node::Array(Numbers::U64(v)) => PyArray1::from_vec(py, v).into_any(),
            Node::Array(Numbers::I64(v)) => PyArray1::from_vec(py, v).into_any(),
            Node::Array(Numbers::Bool(v)) => PyArray1::from_vec(py, v).into_any(),
        })
    }
}

#[derive(Debug)]
pub(crate) enum Error {
    /// A value that is not a number (or a tuple of numbers of one kind): the sequence
    /// being built is not a numeric array.
    NotFlat,
    /// An allocation failed (`memory`).
    Core(PericemError),
    Msg(String),
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NotFlat => f.write_str("not a number"),
            Error::Core(e) => write!(f, "{e}"),
            Error::Msg(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for Error {}

impl ser::Error for Error {
    fn custom<T: fmt::Display>(msg: T) -> Self {
        Error::Msg(msg.to_string())
    }
}

impl From<PericemError> for Error {
    fn from(e: PericemError) -> Self {
        Error::Core(e)
    }
}

#[derive(Clone, Copy)]
enum Scalar {
    F(f64),
    U(u64),
    I(i64),
    B(bool),
}

/// A numeric sequence being flattened: its values, and how many each element gave.
#[derive(Default)]
struct Flat {
    nums: Option<Numbers>,
    /// How many values `nums` holds (kept here: the per-value path reads it).
    values: usize,
    per_element: Option<usize>,
}

impl Flat {
    #[inline]
    fn len(&self) -> usize {
        self.values
    }

    fn reserve(&mut self, extra: usize) -> Result<(), Error> {
        match &mut self.nums {
            None => {}
            Some(Numbers::F64(v)) => memory::reserve(v, WHAT, extra)?,
            Some(Numbers::U32(v)) => memory::reserve(v, WHAT, extra)?,
            Some(Numbers::U64(v)) => memory::reserve(v, WHAT, extra)?,
            Some(Numbers::I64(v)) => memory::reserve(v, WHAT, extra)?,
            Some(Numbers::Bool(v)) => memory::reserve(v, WHAT, extra)?,
        }
        Ok(())
    }

    /// Appends `s`; `NotFlat` when its kind differs from the values so far.
    #[inline]
    fn push(&mut self, s: Scalar) -> Result<(), Error> {
        // the per-value path: room reserved, the kind of the values so far
        match (&mut self.nums, s) {
            (Some(Numbers::F64(v)), Scalar::F(x)) if v.len() < v.capacity() => {
                v.push(x);
                self.values += 1;
                return Ok(());
            }
            (Some(Numbers::Bool(v)), Scalar::B(x)) if v.len() < v.capacity() => {
                v.push(u8::from(x));
                self.values += 1;
                return Ok(());
            }
            _ => {}
        }
        self.push_slow(s)
    }

    #[cold]
    fn push_slow(&mut self, s: Scalar) -> Result<(), Error> {
        if self.nums.is_none() {
            self.nums = Some(match s {
                Scalar::F(_) => Numbers::F64(Vec::new()),
                Scalar::U(_) => Numbers::U32(Vec::new()),
                Scalar::I(_) => Numbers::I64(Vec::new()),
                Scalar::B(_) => Numbers::Bool(Vec::new()),
            });
        }
        match (self.nums.as_mut().unwrap(), s) {
            (Numbers::F64(v), Scalar::F(x)) => memory::push(v, WHAT, x)?,
            (Numbers::U32(v), Scalar::U(x)) => match u32::try_from(x) {
                Ok(x) => memory::push(v, WHAT, x)?,
                Err(_) => {
                    let mut w = memory::collect(WHAT, v.iter().map(|&y| u64::from(y)))?;
                    memory::push(&mut w, WHAT, x)?;
                    self.nums = Some(Numbers::U64(w));
                }
            },
            (Numbers::U64(v), Scalar::U(x)) => memory::push(v, WHAT, x)?,
            (Numbers::I64(v), Scalar::I(x)) => memory::push(v, WHAT, x)?,
            (Numbers::Bool(v), Scalar::B(x)) => memory::push(v, WHAT, u8::from(x))?,
            _ => return Err(Error::NotFlat),
        }
        self.values += 1;
        Ok(())
    }

    /// Records that an element gave `n` values (all elements must give as many); the
    /// first one reserves room for the `rest` elements still to come.
    #[inline]
    fn element_done(&mut self, n: usize, rest: usize) -> Result<(), Error> {
        if self.per_element == Some(n) {
            return Ok(());
        }
        self.first_element(n, rest)
    }

    #[cold]
    fn first_element(&mut self, n: usize, rest: usize) -> Result<(), Error> {
        match self.per_element {
            None => {
                self.per_element = Some(n);
                self.reserve(rest.saturating_mul(n))
            }
            Some(_) => Err(Error::Msg(
                "a sequence whose elements flatten to different lengths".into(),
            )),
        }
    }

    /// Appends a built node (a number or a tuple of them); `NotFlat` for anything else.
    fn push_node(&mut self, n: &Node) -> Result<(), Error> {
        match n {
            Node::Float(x) => self.push(Scalar::F(*x)),
            Node::UInt(x) => self.push(Scalar::U(*x)),
            Node::Int(x) => self.push(Scalar::I(*x)),
            Node::Bool(x) => self.push(Scalar::B(*x)),
            Node::Tuple(v) => v.iter().try_for_each(|e| self.push_node(e)),
            _ => Err(Error::NotFlat),
        }
    }

    fn into_node(self) -> Node {
        Node::Array(self.nums.unwrap_or(Numbers::F64(Vec::new())))
    }
}

/// Converts built values as a sequence: records to columns, numbers to one array,
/// anything else to a list.
fn sequence(nodes: Vec<Node>) -> Result<Node, Error> {
    if nodes.is_empty() {
        return Ok(Node::Array(Numbers::F64(Vec::new())));
    }
    if let Node::Dict(first) = &nodes[0] {
        let keys: Vec<String> = first.iter().map(|(k, _)| k.clone()).collect();
        let same = |n: &Node| matches!(n, Node::Dict(kv) if kv.len() == keys.len() && kv.iter().zip(&keys).all(|((k, _), key)| k == key));
        if nodes.iter().all(same) {
            let mut cols: Vec<Vec<Node>> = Vec::with_capacity(keys.len());
            for _ in &keys {
                cols.push(memory::with_capacity(WHAT, nodes.len())?);
            }
            for n in nodes {
                if let Node::Dict(kv) = n {
                    for (col, (_, v)) in cols.iter_mut().zip(kv) {
                        col.push(v);
                    }
                }
            }
            let mut out = Vec::with_capacity(keys.len());
            for (k, col) in keys.into_iter().zip(cols) {
                out.push((k, sequence(col)?));
            }
            return Ok(Node::Dict(out));
        }
    }
    let mut flat = Flat::default();
    for (i, n) in nodes.iter().enumerate() {
        let before = flat.len();
        match flat.push_node(n) {
            Ok(()) => match flat.element_done(flat.len() - before, nodes.len() - i - 1) {
                Ok(()) => {}
                Err(Error::Msg(_)) => return Ok(Node::List(nodes)),
                Err(e) => return Err(e),
            },
            Err(Error::NotFlat) => return Ok(Node::List(nodes)),
            Err(e) => return Err(e),
        }
    }
    Ok(flat.into_node())
}

/// Builds a [`Node`] from any serializable value.
struct TreeSer;

/// Writes numbers (and tuples of them) into a [`Flat`]; `NotFlat` for anything else.
struct FlatSer<'a>(&'a mut Flat);

macro_rules! not_flat {
    ($($f:ident($($t:ty),*)),* $(,)?) => {
        $(fn $f(self, $(_: $t),*) -> Result<(), Error> { Err(Error::NotFlat) })*
    };
}

impl<'a> ser::Serializer for FlatSer<'a> {
    type Ok = ();
    type Error = Error;
    type SerializeSeq = Impossible<(), Error>;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Impossible<(), Error>;
    type SerializeTupleVariant = Impossible<(), Error>;
    type SerializeMap = Impossible<(), Error>;
    type SerializeStruct = Impossible<(), Error>;
    type SerializeStructVariant = Impossible<(), Error>;

    #[inline]
    fn serialize_bool(self, v: bool) -> Result<(), Error> {
        self.0.push(Scalar::B(v))
    }
    #[inline]
    fn serialize_i8(self, v: i8) -> Result<(), Error> {
        self.0.push(Scalar::I(v.into()))
    }
    #[inline]
    fn serialize_i16(self, v: i16) -> Result<(), Error> {
        self.0.push(Scalar::I(v.into()))
    }
    #[inline]
    fn serialize_i32(self, v: i32) -> Result<(), Error> {
        self.0.push(Scalar::I(v.into()))
    }
    #[inline]
    fn serialize_i64(self, v: i64) -> Result<(), Error> {
        self.0.push(Scalar::I(v))
    }
    #[inline]
    fn serialize_u8(self, v: u8) -> Result<(), Error> {
        self.0.push(Scalar::U(v.into()))
    }
    #[inline]
    fn serialize_u16(self, v: u16) -> Result<(), Error> {
        self.0.push(Scalar::U(v.into()))
    }
    #[inline]
    fn serialize_u32(self, v: u32) -> Result<(), Error> {
        self.0.push(Scalar::U(v.into()))
    }
    #[inline]
    fn serialize_u64(self, v: u64) -> Result<(), Error> {
        self.0.push(Scalar::U(v))
    }
    #[inline]
    fn serialize_f32(self, v: f32) -> Result<(), Error> {
        self.0.push(Scalar::F(v.into()))
    }
    #[inline]
    fn serialize_f64(self, v: f64) -> Result<(), Error> {
        self.0.push(Scalar::F(v))
    }
    #[inline]
    fn serialize_tuple(self, _len: usize) -> Result<Self, Error> {
        Ok(self)
    }

    not_flat!(
        serialize_char(char),
        serialize_str(&str),
        serialize_bytes(&[u8]),
        serialize_none(),
        serialize_unit(),
        serialize_unit_struct(&'static str),
        serialize_unit_variant(&'static str, u32, &'static str),
    );

    fn serialize_some<T: Serialize + ?Sized>(self, _: &T) -> Result<(), Error> {
        Err(Error::NotFlat)
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, _: &T) -> Result<(), Error> {
        Err(Error::NotFlat)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> Result<(), Error> {
        Err(Error::NotFlat)
    }
    fn serialize_seq(self, _: Option<usize>) -> Result<Self::SerializeSeq, Error> {
        Err(Error::NotFlat)
    }
    fn serialize_tuple_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeTupleStruct, Error> {
        Err(Error::NotFlat)
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeTupleVariant, Error> {
        Err(Error::NotFlat)
    }
    fn serialize_map(self, _: Option<usize>) -> Result<Self::SerializeMap, Error> {
        Err(Error::NotFlat)
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<Self::SerializeStruct, Error> {
        Err(Error::NotFlat)
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> Result<Self::SerializeStructVariant, Error> {
        Err(Error::NotFlat)
    }
}

impl ser::SerializeTuple for FlatSer<'_> {
    type Ok = ();
    type Error = Error;
    #[inline]
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        v.serialize(FlatSer(&mut *self.0))
    }
    fn end(self) -> Result<(), Error> {
        Ok(())
    }
}

/// A sequence: flattened into numbers while every element so far is numeric, else its
/// elements as nodes.
struct SeqBuilder {
    len_hint: usize,
    count: usize,
    flat: Option<Flat>,
    nodes: Vec<Node>,
}

impl ser::SerializeSeq for SeqBuilder {
    type Ok = Node;
    type Error = Error;
    #[inline]
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        if let Some(flat) = &mut self.flat {
            let before = flat.len();
            match v.serialize(FlatSer(flat)) {
                Ok(()) => {
                    let rest = self.len_hint.saturating_sub(self.count + 1);
                    flat.element_done(flat.len() - before, rest)?;
                    self.count += 1;
                    return Ok(());
                }
                // the first element decides; its partial values are dropped
                Err(Error::NotFlat) if self.count == 0 => self.flat = None,
                Err(Error::NotFlat) => {
                    return Err(Error::Msg("a sequence mixing numbers with other values".into()));
                }
                Err(e) => return Err(e),
            }
        }
        if self.nodes.is_empty() {
            memory::reserve(&mut self.nodes, WHAT, self.len_hint)?;
        }
        memory::push(&mut self.nodes, WHAT, v.serialize(TreeSer)?)?;
        self.count += 1;
        Ok(())
    }
    fn end(self) -> Result<Node, Error> {
        match self.flat {
            Some(flat) => Ok(flat.into_node()),
            None => sequence(self.nodes),
        }
    }
}

/// A tuple (or tuple struct) outside a numeric sequence; with `variant`, a tuple
/// variant `{variant: (..)}`.
struct TupleBuilder {
    variant: Option<&'static str>,
    items: Vec<Node>,
}

impl TupleBuilder {
    fn push<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        self.items.push(v.serialize(TreeSer)?);
        Ok(())
    }
    fn finish(self) -> Node {
        let t = Node::Tuple(self.items);
        match self.variant {
            Some(name) => Node::Dict(vec![(name.to_string(), t)]),
            None => t,
        }
    }
}

impl ser::SerializeTuple for TupleBuilder {
    type Ok = Node;
    type Error = Error;
    fn serialize_element<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        self.push(v)
    }
    fn end(self) -> Result<Node, Error> {
        Ok(self.finish())
    }
}

impl ser::SerializeTupleStruct for TupleBuilder {
    type Ok = Node;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        self.push(v)
    }
    fn end(self) -> Result<Node, Error> {
        Ok(self.finish())
    }
}

impl ser::SerializeTupleVariant for TupleBuilder {
    type Ok = Node;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        self.push(v)
    }
    fn end(self) -> Result<Node, Error> {
        Ok(self.finish())
    }
}

/// A struct or a map; with `variant`, a struct variant `{variant: {..}}`.
struct DictBuilder {
    variant: Option<&'static str>,
    entries: Vec<(String, Node)>,
    key: Option<String>,
}

impl DictBuilder {
    fn new(variant: Option<&'static str>) -> Self {
        DictBuilder {
            variant,
            entries: Vec::new(),
            key: None,
        }
    }
    fn field<T: Serialize + ?Sized>(&mut self, key: &str, v: &T) -> Result<(), Error> {
        self.entries.push((key.to_string(), v.serialize(TreeSer)?));
        Ok(())
    }
    fn finish(self) -> Node {
        let d = Node::Dict(self.entries);
        match self.variant {
            Some(name) => Node::Dict(vec![(name.to_string(), d)]),
            None => d,
        }
    }
}

impl ser::SerializeMap for DictBuilder {
    type Ok = Node;
    type Error = Error;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, k: &T) -> Result<(), Error> {
        self.key = Some(match k.serialize(TreeSer)? {
            Node::Str(s) => s,
            Node::UInt(u) => u.to_string(),
            Node::Int(i) => i.to_string(),
            _ => return Err(Error::Msg("a map key that is not a string or an integer".into())),
        });
        Ok(())
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), Error> {
        let key = self
            .key
            .take()
            .ok_or_else(|| Error::Msg("a map value without a key".into()))?;
        self.field(&key, v)
    }
    fn end(self) -> Result<Node, Error> {
        Ok(self.finish())
    }
}

impl ser::SerializeStruct for DictBuilder {
    type Ok = Node;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> Result<(), Error> {
        self.field(key, v)
    }
    fn end(self) -> Result<Node, Error> {
        Ok(self.finish())
    }
}

impl ser::SerializeStructVariant for DictBuilder {
    type Ok = Node;
    type Error = Error;
    fn serialize_field<T: Serialize + ?Sized>(&mut self, key: &'static str, v: &T) -> Result<(), Error> {
        self.field(key, v)
    }
    fn end(self) -> Result<Node, Error> {
        Ok(self.finish())
    }
}

impl ser::Serializer for TreeSer {
    type Ok = Node;
    type Error = Error;
    type SerializeSeq = SeqBuilder;
    type SerializeTuple = TupleBuilder;
    type SerializeTupleStruct = TupleBuilder;
    type SerializeTupleVariant = TupleBuilder;
    type SerializeMap = DictBuilder;
    type SerializeStruct = DictBuilder;
    type SerializeStructVariant = DictBuilder;

    fn serialize_bool(self, v: bool) -> Result<Node, Error> {
        Ok(Node::Bool(v))
    }
    fn serialize_i8(self, v: i8) -> Result<Node, Error> {
        Ok(Node::Int(v.into()))
    }
    fn serialize_i16(self, v: i16) -> Result<Node, Error> {
        Ok(Node::Int(v.into()))
    }
    fn serialize_i32(self, v: i32) -> Result<Node, Error> {
        Ok(Node::Int(v.into()))
    }
    fn serialize_i64(self, v: i64) -> Result<Node, Error> {
        Ok(Node::Int(v))
    }
    fn serialize_u8(self, v: u8) -> Result<Node, Error> {
        Ok(Node::UInt(v.into()))
    }
    fn serialize_u16(self, v: u16) -> Result<Node, Error> {
        Ok(Node::UInt(v.into()))
    }
    fn serialize_u32(self, v: u32) -> Result<Node, Error> {
        Ok(Node::UInt(v.into()))
    }
    fn serialize_u64(self, v: u64) -> Result<Node, Error> {
        Ok(Node::UInt(v))
    }
    fn serialize_f32(self, v: f32) -> Result<Node, Error> {
        Ok(Node::Float(v.into()))
    }
    fn serialize_f64(self, v: f64) -> Result<Node, Error> {
        Ok(Node::Float(v))
    }
    fn serialize_char(self, v: char) -> Result<Node, Error> {
        Ok(Node::Str(v.to_string()))
    }
    fn serialize_str(self, v: &str) -> Result<Node, Error> {
        Ok(Node::Str(v.to_string()))
    }
    fn serialize_bytes(self, _: &[u8]) -> Result<Node, Error> {
        Err(Error::Msg("bytes are not supported".into()))
    }
    fn serialize_none(self) -> Result<Node, Error> {
        Ok(Node::None)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<Node, Error> {
        Ok(Node::Some(Box::new(v.serialize(TreeSer)?)))
    }
    fn serialize_unit(self) -> Result<Node, Error> {
        Ok(Node::None)
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<Node, Error> {
        Ok(Node::None)
    }
    fn serialize_unit_variant(self, _: &'static str, _: u32, variant: &'static str) -> Result<Node, Error> {
        Ok(Node::Str(variant.to_string()))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(self, _: &'static str, v: &T) -> Result<Node, Error> {
        v.serialize(TreeSer)
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        v: &T,
    ) -> Result<Node, Error> {
        Ok(Node::Dict(vec![(variant.to_string(), v.serialize(TreeSer)?)]))
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<SeqBuilder, Error> {
        Ok(SeqBuilder {
            len_hint: len.unwrap_or(0),
            count: 0,
            flat: Some(Flat::default()),
            nodes: Vec::new(),
        })
    }
    fn serialize_tuple(self, len: usize) -> Result<TupleBuilder, Error> {
        Ok(TupleBuilder {
            variant: None,
            items: Vec::with_capacity(len),
        })
    }
    fn serialize_tuple_struct(self, _: &'static str, len: usize) -> Result<TupleBuilder, Error> {
        self.serialize_tuple(len)
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        len: usize,
    ) -> Result<TupleBuilder, Error> {
        Ok(TupleBuilder {
            variant: Some(variant),
            items: Vec::with_capacity(len),
        })
    }
    fn serialize_map(self, _: Option<usize>) -> Result<DictBuilder, Error> {
        Ok(DictBuilder::new(None))
    }
    fn serialize_struct(self, _: &'static str, _: usize) -> Result<DictBuilder, Error> {
        Ok(DictBuilder::new(None))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        _: usize,
    ) -> Result<DictBuilder, Error> {
        Ok(DictBuilder::new(Some(variant)))
    }
}
