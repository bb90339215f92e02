//! A language-neutral description of the schema types, generated from the Rust types.
//!
//! Every bus type is declared with [`schema_struct!`](crate::schema_struct) or
//! [`schema_enum!`](crate::schema_enum), which emit both the Rust type and its [`Describe`]
//! implementation, so the description cannot drift from the code. [`registry`](crate::registry)
//! collects every type reachable from the bus samples; `schemas/schema.json` is its JSON form,
//! checked in and compared by a test.
//!
//! Wire format of each type kind (bincode 2, fixed-width little-endian integers):
//! `f64` 8 bytes IEEE-754; `u8`/`bool` 1 byte; `u32` 4; `u64`/`i64` 8; `string` u64 length + UTF-8;
//! `array` N items back to back, no length; `vec` u64 count + items; `option` u8 tag (0 none,
//! 1 some) + item; `enum` (unit variants only) u32 variant index; `struct` fields in order.

use serde::Serialize;
use std::collections::BTreeMap;

/// How a field's type is written on the wire.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TypeRef {
    /// A primitive: `f64`, `u8`, `u32`, `u64`, `i64`, `bool`, `string`.
    Prim { name: &'static str },
    /// A fixed-size array (no length prefix).
    Array { len: usize, item: Box<TypeRef> },
    /// A variable-length sequence (u64 count prefix).
    Vec { item: Box<TypeRef> },
    /// An optional value (u8 tag prefix).
    Option { item: Box<TypeRef> },
    /// A named struct or enum from the registry.
    Named { name: &'static str },
}

/// One field of a struct.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FieldDesc {
    pub name: &'static str,
    #[serde(rename = "type")]
    pub ty: TypeRef,
    pub doc: String,
}

/// A named type: a struct (fields in wire order) or a unit-variant enum.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TypeDesc {
    Struct {
        doc: String,
        fields: Vec<FieldDesc>,
    },
    Enum {
        doc: String,
        /// Variant names in wire order (index = u32 discriminant).
        variants: Vec<&'static str>,
    },
}

/// Every named type, by name (sorted, so the JSON is stable).
#[derive(Debug, Default, Clone, Serialize)]
pub struct Registry {
    pub types: BTreeMap<&'static str, TypeDesc>,
}

impl Registry {
    /// Records a type; returns false when it was already known (stops recursion).
    pub fn insert(&mut self, name: &'static str, desc: TypeDesc) -> bool {
        if self.types.contains_key(name) {
            return false;
        }
        self.types.insert(name, desc);
        true
    }
}

/// A type that can describe its wire layout.
pub trait Describe {
    fn type_ref() -> TypeRef;
    /// Adds this type and every type it contains to the registry.
    fn collect(_reg: &mut Registry) {}
}

macro_rules! prim {
    ($($t:ty => $n:literal),*) => {$(
        impl Describe for $t {
            fn type_ref() -> TypeRef { TypeRef::Prim { name: $n } }
        }
    )*};
}
prim!(f64 => "f64", u8 => "u8", u32 => "u32", u64 => "u64", i64 => "i64", bool => "bool", String => "string");

impl<T: Describe, const N: usize> Describe for [T; N] {
    fn type_ref() -> TypeRef {
        TypeRef::Array {
            len: N,
            item: Box::new(T::type_ref()),
        }
    }
    fn collect(reg: &mut Registry) {
        T::collect(reg)
    }
}

impl<T: Describe> Describe for Vec<T> {
    fn type_ref() -> TypeRef {
        TypeRef::Vec {
            item: Box::new(T::type_ref()),
        }
    }
    fn collect(reg: &mut Registry) {
        T::collect(reg)
    }
}

impl<T: Describe> Describe for Option<T> {
    fn type_ref() -> TypeRef {
        TypeRef::Option {
            item: Box::new(T::type_ref()),
        }
    }
    fn collect(reg: &mut Registry) {
        T::collect(reg)
    }
}

/// Joins doc-comment lines into one trimmed paragraph.
pub fn join_doc(lines: &[&str]) -> String {
    lines
        .iter()
        .map(|l| l.trim())
        .collect::<Vec<_>>()
        .join(" ")
        .trim()
        .to_string()
}

/// Declares a bus struct and its [`Describe`] implementation in one go.
#[macro_export]
macro_rules! schema_struct {
    (
        $(#[doc = $doc:literal])*
        pub struct $name:ident {
            $( $(#[doc = $fdoc:literal])* $(#[serde $sattr:tt])? pub $field:ident : $ty:ty ),* $(,)?
        }
    ) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
        pub struct $name {
            $( $(#[doc = $fdoc])* $(#[serde $sattr])? pub $field: $ty ),*
        }
        impl $crate::wire::Wire for $name {
            const MIN_BYTES: usize = 0 $(+ <$ty as $crate::wire::Wire>::MIN_BYTES)*;
            #[inline]
            fn put(&self, out: &mut Vec<u8>) {
                $( $crate::wire::Wire::put(&self.$field, out); )*
            }
            #[inline]
            fn get(
                r: &mut $crate::wire::Reader<'_>,
            ) -> Result<Self, $crate::codec::CodecError> {
                // Struct fields are evaluated in the order written: the wire order.
                Ok(Self { $( $field: $crate::wire::Wire::get(r)? ),* })
            }
        }
        impl $crate::describe::Describe for $name {
            fn type_ref() -> $crate::describe::TypeRef {
                $crate::describe::TypeRef::Named { name: stringify!($name) }
            }
            fn collect(reg: &mut $crate::describe::Registry) {
                let desc = $crate::describe::TypeDesc::Struct {
                    doc: $crate::describe::join_doc(&[$($doc),*]),
                    fields: vec![$(
                        $crate::describe::FieldDesc {
                            name: stringify!($field),
                            ty: <$ty as $crate::describe::Describe>::type_ref(),
                            doc: $crate::describe::join_doc(&[$($fdoc),*]),
                        }
                    ),*],
                };
                if reg.insert(stringify!($name), desc) {
                    $( <$ty as $crate::describe::Describe>::collect(reg); )*
                }
            }
        }
    };
}

/// Declares a unit-variant bus enum (u32 discriminant on the wire) and its description.
#[macro_export]
macro_rules! schema_enum {
    (
        $(#[doc = $doc:literal])*
        pub enum $name:ident {
            $( $(#[doc = $vdoc:literal])* $variant:ident ),* $(,)?
        }
    ) => {
        $(#[doc = $doc])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize)]
        pub enum $name {
            $( $(#[doc = $vdoc])* $variant ),*
        }
        impl $name {
            /// Every variant, in wire order.
            pub const ALL: &'static [$name] = &[$($name::$variant),*];
            /// The variant's name as written in the schema description.
            pub fn name(self) -> &'static str {
                match self { $($name::$variant => stringify!($variant)),* }
            }
        }
        impl $crate::wire::Wire for $name {
            const MIN_BYTES: usize = 4;
            #[inline]
            fn put(&self, out: &mut Vec<u8>) {
                $crate::wire::Wire::put(&(*self as u32), out);
            }
            #[inline]
            fn get(
                r: &mut $crate::wire::Reader<'_>,
            ) -> Result<Self, $crate::codec::CodecError> {
                let at = r.position();
                let i = <u32 as $crate::wire::Wire>::get(r)?;
                Self::ALL.get(i as usize).copied().ok_or_else(|| {
                    $crate::codec::CodecError::Garbage(format!(
                        "{} has no variant {i} (byte {at})",
                        stringify!($name)
                    ))
                })
            }
        }
        impl $crate::describe::Describe for $name {
            fn type_ref() -> $crate::describe::TypeRef {
                $crate::describe::TypeRef::Named { name: stringify!($name) }
            }
            fn collect(reg: &mut $crate::describe::Registry) {
                reg.insert(stringify!($name), $crate::describe::TypeDesc::Enum {
                    doc: $crate::describe::join_doc(&[$($doc),*]),
                    variants: vec![$(stringify!($variant)),*],
                });
            }
        }
    };
}
