//! naga's reflection of a compute shader's interface: its bindings, push constants, workgroup
//! size and specialisation constants. build.rs compiles this same file to reflect every embedded
//! shader once, at build time (`shader::shader_interface` reads what it wrote); the library
//! uses it for SPIR-V a caller hands it, and the tests check that both agree.
//!
//! It depends on naga and serde only, so that the build script can include it by path.

use naga::{AddressSpace, StorageAccess, TypeInner};
use serde::{Deserialize, Serialize};

/// How a descriptor binding is accessed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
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
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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

/// A specialisation constant as the shader declares it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpecConstant {
    /// `constant_id`.
    pub id: u32,
    /// Its name in the GLSL (`LIGHT_COUNT`): what a pipeline sets it by.
    pub name: String,
    /// Whether it is a `bool` (else a 32-bit integer).
    pub boolean: bool,
}

/// The interface of a compute shader, as reflected from its SPIR-V: what a pipeline is made from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ShaderInterface {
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
}

/// Parses and validates `spirv` with naga and reflects its interface; the error says what is
/// wrong (the caller names the shader).
pub fn reflect(name: &str, spirv: &[u8]) -> Result<(ShaderInterface, naga::Module), String> {
    let module = naga::front::spv::parse_u8_slice(spirv, &naga::front::spv::Options::default())
        .map_err(|e| format!("naga cannot parse the SPIR-V: {e}"))?;
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::all())
        .validate(&module)
        .map_err(|e| format!("naga validation failed: {}", e.as_inner()))?;
    let mut layouter = naga::proc::Layouter::default();
    layouter.update(module.to_ctx()).map_err(|e| format!("layout: {e}"))?;
    let entry = match module.entry_points.as_slice() {
        [e] if e.stage == naga::ShaderStage::Compute => e,
        _ => return Err("expected exactly one compute entry point".into()),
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
                TypeInner::Image { class: naga::ImageClass::Storage { .. }, .. } => BindingKind::TexelImage,
                _ => return Err(format!("{:?}: only storage images are bound", var.name)),
            },
            _ => continue,
        };
        let Some(rb) = &var.binding else {
            return Err(format!("buffer {:?} has no binding", var.name));
        };
        let non_empty = |n: &Option<String>| n.clone().filter(|n| !n.is_empty());
        let block = non_empty(&module.types[var.ty].name).or_else(|| non_empty(&var.name));
        bindings.push(BindingInfo {
            set: rb.group,
            binding: rb.binding,
            kind,
            name: block.unwrap_or_else(|| format!("binding {}", rb.binding)),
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
    let interface = ShaderInterface {
        name: name.to_owned(),
        bindings,
        push_constant_size,
        workgroup_size: entry.workgroup_size,
        spec_constants,
    };
    Ok((interface, module))
}
