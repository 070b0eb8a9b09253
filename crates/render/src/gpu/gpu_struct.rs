//! Rust structs that cross to the GPU and the WGSL structs they mirror. Each implements
//! [`GpuStruct`] through [`gpu_struct!`], which records its named fields with their offsets and
//! sizes; a test checks every one against naga's layout of the WGSL struct (member names, offsets
//! and sizes, and the struct's size), so that a field added, dropped or reordered in one twin
//! fails the build's tests instead of a render.

/// One named (non-padding) field of a [`GpuStruct`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    /// The field's name, which the WGSL member shares.
    pub name: &'static str,
    /// Byte offset.
    pub offset: usize,
    /// Byte size.
    pub size: usize,
}

/// A `#[repr(C)]` struct with a WGSL twin.
pub trait GpuStruct: bytemuck::Pod {
    /// The module (a `shaders/` path without `.wgsl`) whose composed text declares the twin.
    const MODULE: &'static str;
    /// The WGSL struct's name.
    const WGSL_NAME: &'static str;
    /// The named fields in declaration order (padding, `_`-prefixed, left out).
    fn fields() -> Vec<Field>;
}

/// The size of the field `f` selects (for [`gpu_struct!`]).
pub fn field_size<T, F>(_: impl Fn(&T) -> &F) -> usize {
    std::mem::size_of::<F>()
}

/// `gpu_struct!(Type, "module", "WgslName", [field, ...])` implements [`GpuStruct`] for `Type`.
#[macro_export]
macro_rules! gpu_struct {
    ($ty:ty, $module:literal, $wgsl:literal, [$($field:ident),* $(,)?]) => {
        impl $crate::gpu::gpu_struct::GpuStruct for $ty {
            const MODULE: &'static str = $module;
            const WGSL_NAME: &'static str = $wgsl;
            fn fields() -> Vec<$crate::gpu::gpu_struct::Field> {
                vec![$($crate::gpu::gpu_struct::Field {
                    name: stringify!($field),
                    offset: std::mem::offset_of!($ty, $field),
                    size: $crate::gpu::gpu_struct::field_size(|s: &$ty| &s.$field),
                }),*]
            }
        }
    };
}

/// What a [`GpuStruct`] check compares: the WGSL or the Rust side's size and its named fields
/// as (name, offset, size), bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Shape {
    /// Struct size, bytes.
    pub size: usize,
    /// Named fields in order.
    pub fields: Vec<(String, usize, usize)>,
}

/// The Rust side of `T`.
pub fn rust_shape<T: GpuStruct>() -> Shape {
    Shape {
        size: std::mem::size_of::<T>(),
        fields: T::fields()
            .into_iter()
            .map(|f| (f.name.to_string(), f.offset, f.size))
            .collect(),
    }
}

/// naga's layout of struct `name` in module `m` (fields named `_...` left out), or why there
/// is none.
pub fn wgsl_shape(m: &naga::Module, name: &str) -> Result<Shape, String> {
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(m.to_ctx()).map_err(|e| e.to_string())?;
    let (handle, ty) = m
        .types
        .iter()
        .find(|(_, t)| t.name.as_deref() == Some(name))
        .ok_or_else(|| format!("no struct {name}"))?;
    let naga::TypeInner::Struct { members, .. } = &ty.inner else {
        return Err(format!("{name} is not a struct"));
    };
    let fields = members
        .iter()
        .filter_map(|mem| {
            let n = mem.name.as_deref()?;
            if n.starts_with('_') {
                return None;
            }
            Some((
                n.to_string(),
                mem.offset as usize,
                layouter[mem.ty].size as usize,
            ))
        })
        .collect();
    Ok(Shape {
        size: layouter[handle].size as usize,
        fields,
    })
}

/// Compares `T` with its WGSL twin in `module` (the composed [`GpuStruct::MODULE`]); the
/// error says where they differ.
pub fn check<T: GpuStruct>(module: &naga::Module) -> Result<(), String> {
    let wgsl = wgsl_shape(module, T::WGSL_NAME)
        .map_err(|e| format!("shaders/{}.wgsl (with imports): {e}", T::MODULE))?;
    let rust = rust_shape::<T>();
    if wgsl == rust {
        return Ok(());
    }
    let mut why = format!(
        "{} (Rust, {} bytes) and struct {} of shaders/{}.wgsl ({} bytes) differ:",
        std::any::type_name::<T>(),
        rust.size,
        T::WGSL_NAME,
        T::MODULE,
        wgsl.size
    );
    for i in 0..rust.fields.len().max(wgsl.fields.len()) {
        let show = |f: Option<&(String, usize, usize)>| {
            f.map(|(name, offset, size)| format!("{name} at byte {offset} ({size} bytes)"))
                .unwrap_or_else(|| "-".into())
        };
        let (r, w) = (rust.fields.get(i), wgsl.fields.get(i));
        if r != w {
            why.push_str(&format!(
                "\n  field {i}: Rust {}, WGSL {}",
                show(r),
                show(w)
            ));
        }
    }
    Err(why)
}
