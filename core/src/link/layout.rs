//! Payload layouts as data: each message lists its fields in wire order, with type, count, unit and
//! meaning. The offsets follow from the order (fields are packed, no padding), so the table is the one
//! place a layout is written down; the docs' byte tables and the C header's offsets are rendered
//! from it, and tests hold the encoders to it.

/// A field's wire type; every multi-byte type is little-endian.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Ty {
    /// Unsigned byte.
    U8,
    /// Unsigned 16-bit.
    U16,
    /// Signed 16-bit, two's complement.
    I16,
    /// Unsigned 32-bit.
    U32,
    /// Signed 32-bit, two's complement.
    I32,
}

impl Ty {
    /// Size of one element, bytes.
    pub const fn size(self) -> usize {
        match self {
            Ty::U8 => 1,
            Ty::U16 | Ty::I16 => 2,
            Ty::U32 | Ty::I32 => 4,
        }
    }

    /// The C11 `<stdint.h>` name.
    pub const fn c_name(self) -> &'static str {
        match self {
            Ty::U8 => "uint8_t",
            Ty::U16 => "uint16_t",
            Ty::I16 => "int16_t",
            Ty::U32 => "uint32_t",
            Ty::I32 => "int32_t",
        }
    }
}

/// One field of a payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Its name (snake case, as in the Rust struct).
    pub name: &'static str,
    /// Element type.
    pub ty: Ty,
    /// Elements: 1, or 3 for a per-joint array (joint 0 first).
    pub count: usize,
    /// Unit, or a format such as `Q8.8`.
    pub unit: &'static str,
    /// What it means.
    pub meaning: &'static str,
}

impl Field {
    /// A single value.
    pub const fn one(
        name: &'static str,
        ty: Ty,
        unit: &'static str,
        meaning: &'static str,
    ) -> Self {
        Self {
            name,
            ty,
            count: 1,
            unit,
            meaning,
        }
    }

    /// One value per joint.
    pub const fn per_joint(
        name: &'static str,
        ty: Ty,
        unit: &'static str,
        meaning: &'static str,
    ) -> Self {
        Self {
            name,
            ty,
            count: 3,
            unit,
            meaning,
        }
    }

    /// Size, bytes.
    pub const fn size(&self) -> usize {
        self.ty.size() * self.count
    }
}

/// The sum of the fields' sizes, bytes.
pub const fn payload_size(fields: &[Field]) -> usize {
    let mut n = 0;
    let mut i = 0;
    while i < fields.len() {
        n += fields[i].size();
        i += 1;
    }
    n
}

/// Byte offset of the field called `name`, if there is one.
pub const fn offset_of(fields: &[Field], name: &str) -> Option<usize> {
    let mut offset = 0;
    let mut i = 0;
    while i < fields.len() {
        if str_eq(fields[i].name, name) {
            return Some(offset);
        }
        offset += fields[i].size();
        i += 1;
    }
    None
}

/// Byte offset of `name`, for the layouts' own field names (0 for a name not in the table, which
/// a test rules out for every name the code uses).
pub(crate) const fn offset(fields: &[Field], name: &str) -> usize {
    match offset_of(fields, name) {
        Some(o) => o,
        None => 0,
    }
}

const fn str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    const F: &[Field] = &[
        Field::one("a", Ty::U8, "", ""),
        Field::per_joint("b", Ty::I32, "", ""),
        Field::one("c", Ty::U16, "", ""),
    ];

    #[test]
    fn offsets_follow_the_order() {
        assert_eq!(offset_of(F, "a"), Some(0));
        assert_eq!(offset_of(F, "b"), Some(1));
        assert_eq!(offset_of(F, "c"), Some(13));
        assert_eq!(offset_of(F, "d"), None);
        assert_eq!(payload_size(F), 15);
    }
}
