//! The embedded SPIR-V modules and their interfaces, reflected with naga.

use super::error::GpuError;
use naga::{AddressSpace, StorageAccess, TypeInner};

include!(concat!(env!("OUT_DIR"), "/shaders.rs"));

/// SPIR-V bytes of the compiled shader `name` (the file stem of `shaders/NAME.comp`), as
/// glslang wrote it: the module naga validates and reflects.
pub fn shader_spirv(name: &str) -> Result<&'static [u8], GpuError> {
    find(name).map(|(_, plain, _)| *plain)
}

/// The same shader optimised for size: the module the driver is given. Its interface is a part
/// of the plain module's (the optimiser may drop bindings and specialisation constants a shader
/// never reads), so the plain module's reflection describes it.
pub fn shader_code(name: &str) -> Result<&'static [u8], GpuError> {
    find(name).map(|(_, _, optimised)| *optimised)
}

fn find(name: &str) -> Result<&'static (&'static str, &'static [u8], &'static [u8]), GpuError> {
    SHADERS.iter().find(|(n, ..)| *n == name).ok_or_else(|| GpuError::UnknownShader(name.to_owned()))
}

/// How a descriptor binding is accessed.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BindingKind {
    /// A uniform buffer.
    Uniform,
    /// A storage buffer; `read_only` when the shader never writes it.
    Storage {
        /// The shader only reads this buffer.
        read_only: bool,
    },
    /// A storage image read with `imageLoad`: a table made by `upload_texels` in submit.rs.
    TexelImage,
}

/// One descriptor binding of a shader.
#[derive(Clone, Debug, PartialEq)]
pub struct BindingInfo {
    /// Descriptor set.
    pub set: u32,
    /// Binding number within the set.
    pub binding: u32,
    /// Buffer kind.
    pub kind: BindingKind,
    /// The block's name (`Lines` in `buffer Lines { … }`): what a pass binds a buffer by. A
    /// block without a type name goes by its variable's name.
    pub name: String,
    /// Minimum buffer size in bytes: the fixed part plus one element of a runtime array.
    pub min_size: u64,
}

/// A member of a reflected struct: name and byte offset.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MemberLayout {
    /// Member name.
    pub name: String,
    /// Byte offset within the struct.
    pub offset: u32,
}

/// Layout of a struct type as the shader sees it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct StructLayout {
    /// Size in bytes (the array stride when used in an array).
    pub size: u32,
    /// Members in declaration order.
    pub members: Vec<MemberLayout>,
}

/// A specialisation constant as the shader declares it.
#[derive(Clone, Debug, PartialEq)]
pub struct SpecConstant {
    /// `constant_id`.
    pub id: u32,
    /// Its name in the GLSL (`LIGHT_COUNT`): what a pipeline sets it by.
    pub name: String,
    /// Whether it is a `bool` (else a 32-bit integer).
    pub boolean: bool,
}

/// The interface of a compute shader, as reflected from its SPIR-V.
#[derive(Debug)]
pub struct ShaderInfo {
    /// Shader name.
    pub name: String,
    /// Bindings sorted by (set, binding).
    pub bindings: Vec<BindingInfo>,
    /// Size of the push-constant block in bytes (0 if none).
    pub push_constant_size: u32,
    /// Local workgroup size.
    pub workgroup_size: [u32; 3],
    /// Specialisation constants, in declaration order.
    pub spec_constants: Vec<SpecConstant>,
    module: naga::Module,
}

impl ShaderInfo {
    /// Parses and validates `spirv` with naga and reflects its interface.
    pub fn reflect(name: &str, spirv: &[u8]) -> Result<Self, GpuError> {
        let err = |message: String| GpuError::Reflection { shader: name.to_owned(), message };
        let module = naga::front::spv::parse_u8_slice(spirv, &naga::front::spv::Options::default())
            .map_err(|e| err(format!("naga cannot parse the SPIR-V: {e}")))?;
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
            .validate(&module)
            .map_err(|e| err(format!("naga validation failed: {}", e.as_inner())))?;
        let mut layouter = naga::proc::Layouter::default();
        layouter.update(module.to_ctx()).map_err(|e| err(format!("layout: {e}")))?;
        let entry = match module.entry_points.as_slice() {
            [e] if e.stage == naga::ShaderStage::Compute => e,
            _ => return Err(err("expected exactly one compute entry point".into())),
        };
        let mut bindings = Vec::new();
        let mut push_constant_size = 0;
        for (_, var) in module.global_variables.iter() {
            let size = || -> u64 {
                let ty = &module.types[var.ty];
                match &ty.inner {
                    TypeInner::Struct { members, span } => {
                        match members.last().map(|m| &module.types[m.ty].inner) {
                            Some(TypeInner::Array { size: naga::ArraySize::Dynamic, stride, .. }) => {
                                u64::from(members.last().map_or(0, |m| m.offset) + stride)
                            }
                            _ => u64::from(*span),
                        }
                    }
                    TypeInner::Array { size: naga::ArraySize::Dynamic, stride, .. } => u64::from(*stride),
                    _ => u64::from(layouter[var.ty].size),
                }
            };
            let kind = match var.space {
                AddressSpace::Uniform => BindingKind::Uniform,
                AddressSpace::Storage { access } => {
                    BindingKind::Storage { read_only: !access.contains(StorageAccess::STORE) }
                }
                AddressSpace::Immediate => {
                    push_constant_size = layouter[var.ty].size;
                    continue;
                }
                AddressSpace::Handle => match module.types[var.ty].inner {
                    TypeInner::Image { class: naga::ImageClass::Storage { .. }, .. } => {
                        BindingKind::TexelImage
                    }
                    _ => return Err(err(format!("{:?}: only storage images are bound", var.name))),
                },
                _ => continue,
            };
            let Some(rb) = &var.binding else {
                return Err(err(format!("buffer {:?} has no binding", var.name)));
            };
            let non_empty = |n: &Option<String>| n.clone().filter(|n| !n.is_empty());
            let name = non_empty(&module.types[var.ty].name).or_else(|| non_empty(&var.name));
            bindings.push(BindingInfo {
                set: rb.group,
                binding: rb.binding,
                kind,
                name: name.unwrap_or_else(|| format!("binding {}", rb.binding)),
                min_size: if kind == BindingKind::TexelImage { 0 } else { size() },
            });
        }
        bindings.sort_by_key(|b| (b.set, b.binding));
        let spec_constants = module
            .overrides
            .iter()
            .filter_map(|(_, o)| {
                let boolean = matches!(
                    module.types[o.ty].inner,
                    TypeInner::Scalar(naga::Scalar { kind: naga::ScalarKind::Bool, .. })
                );
                o.id.map(|id| SpecConstant {
                    id: u32::from(id),
                    name: o.name.clone().unwrap_or_default(),
                    boolean,
                })
            })
            .collect();
        Ok(Self {
            name: name.to_owned(),
            bindings,
            push_constant_size,
            workgroup_size: entry.workgroup_size,
            spec_constants,
            module,
        })
    }

    /// Layout of the struct type named `type_name` (as written in the GLSL), if the shader has it.
    pub fn struct_layout(&self, type_name: &str) -> Option<StructLayout> {
        self.module.types.iter().find_map(|(_, ty)| match &ty.inner {
            TypeInner::Struct { members, span } if ty.name.as_deref() == Some(type_name) => {
                Some(StructLayout {
                    size: *span,
                    members: members
                        .iter()
                        .map(|m| MemberLayout { name: m.name.clone().unwrap_or_default(), offset: m.offset })
                        .collect(),
                })
            }
            _ => None,
        })
    }
}
