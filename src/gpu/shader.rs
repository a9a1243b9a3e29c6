//! The embedded SPIR-V modules and their interfaces, reflected with naga.

use super::error::GpuError;
use super::reflect::reflect;
pub use super::reflect::{BindingInfo, BindingKind, ShaderInterface, SpecConstant};
use naga::TypeInner;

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

/// The interface of the embedded shader `name`, as naga reflected its plain module when the
/// crate was built (build.rs): a pipeline needs no parse or validation of SPIR-V at run time.
pub fn shader_interface(name: &str) -> Result<ShaderInterface, GpuError> {
    let json = INTERFACES
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, json)| *json)
        .ok_or_else(|| GpuError::UnknownShader(name.to_owned()))?;
    serde_json::from_str(json).map_err(|e| GpuError::Reflection {
        shader: name.to_owned(),
        message: format!("its build-time interface does not read back: {e}"),
    })
}

fn find(name: &str) -> Result<&'static (&'static str, &'static [u8], &'static [u8]), GpuError> {
    SHADERS.iter().find(|(n, ..)| *n == name).ok_or_else(|| GpuError::UnknownShader(name.to_owned()))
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

/// A shader's interface with the naga module it was reflected from (for its struct layouts).
#[derive(Debug)]
pub struct ShaderInfo {
    /// The reflected interface.
    pub interface: ShaderInterface,
    module: naga::Module,
}

impl std::ops::Deref for ShaderInfo {
    type Target = ShaderInterface;

    fn deref(&self) -> &ShaderInterface {
        &self.interface
    }
}

impl ShaderInfo {
    /// Parses and validates `spirv` with naga and reflects its interface.
    pub fn reflect(name: &str, spirv: &[u8]) -> Result<Self, GpuError> {
        let (interface, module) = reflect(name, spirv)
            .map_err(|message| GpuError::Reflection { shader: name.to_owned(), message })?;
        Ok(Self { interface, module })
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
