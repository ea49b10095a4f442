//! A machine-readable description of the payload layouts, used by the layout
//! tests (Rust, C header, Python ctypes) and by tools that print payloads.

/// The primitive element type of a payload field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Scalar {
    /// `u32` (`uint32_t`, `ctypes.c_uint32`).
    U32,
    /// `u64` (`uint64_t`, `ctypes.c_uint64`).
    U64,
    /// `f64` (`double`, `ctypes.c_double`).
    F64,
}

impl Scalar {
    /// Size of one element in bytes.
    pub const fn size(self) -> usize {
        match self {
            Scalar::U32 => 4,
            Scalar::U64 | Scalar::F64 => 8,
        }
    }

    /// Short name: `u32`, `u64`, `f64`.
    pub const fn name(self) -> &'static str {
        match self {
            Scalar::U32 => "u32",
            Scalar::U64 => "u64",
            Scalar::F64 => "f64",
        }
    }
}

/// The type of a payload field: a scalar or a fixed array of scalars.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldType {
    /// Element type.
    pub scalar: Scalar,
    /// Number of elements; `None` for a plain scalar, `Some(n)` for `[scalar; n]`.
    pub array_len: Option<usize>,
}

impl FieldType {
    /// Size of the field in bytes.
    pub const fn size(&self) -> usize {
        match self.array_len {
            None => self.scalar.size(),
            Some(n) => n * self.scalar.size(),
        }
    }
}

impl std::fmt::Display for FieldType {
    /// `u64`, `f64[3]`, …: the notation the layout tests compare.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.array_len {
            None => f.write_str(self.scalar.name()),
            Some(n) => write!(f, "{}[{n}]", self.scalar.name()),
        }
    }
}

/// One field of a payload: name, byte offset and type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldLayout {
    /// Field name, identical in Rust, C and Python.
    pub name: &'static str,
    /// Byte offset from the start of the payload.
    pub offset: usize,
    /// Field type.
    pub ty: FieldType,
}

/// Field types that may appear in a payload.
pub(crate) trait HasFieldType {
    const TYPE: FieldType;
}

macro_rules! scalar_field {
    ($t:ty, $s:expr) => {
        impl HasFieldType for $t {
            const TYPE: FieldType = FieldType {
                scalar: $s,
                array_len: None,
            };
        }
        impl<const N: usize> HasFieldType for [$t; N] {
            const TYPE: FieldType = FieldType {
                scalar: $s,
                array_len: Some(N),
            };
        }
    };
}

scalar_field!(u32, Scalar::U32);
scalar_field!(u64, Scalar::U64);
scalar_field!(f64, Scalar::F64);

/// Declares a payload struct and its `FIELDS` table from one field list, so
/// that the table cannot drift from the struct.
macro_rules! payload {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$fmeta:meta])* pub $field:ident : $fty:ty ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        pub struct $name {
            $( $(#[$fmeta])* pub $field: $fty ),*
        }

        impl $name {
            /// Every field in declaration order with its offset and type (the frozen layout).
            pub const FIELDS: &'static [$crate::layout::FieldLayout] = &[
                $( $crate::layout::FieldLayout {
                    name: stringify!($field),
                    offset: ::core::mem::offset_of!($name, $field),
                    ty: <$fty as $crate::layout::HasFieldType>::TYPE,
                } ),*
            ];
        }
    };
}

pub(crate) use payload;
