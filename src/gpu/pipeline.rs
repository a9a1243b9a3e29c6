//! Compute pipelines whose layouts come from naga's reflection of the SPIR-V.

use super::device::DeviceShared;
use super::error::{GpuError, VkContext};
use super::shader::{shader_code, shader_interface, BindingKind, ShaderInterface};
use ash::vk;
use std::sync::Arc;

/// A specialisation constant's name in the shader and its value.
pub type Spec = (&'static str, SpecValue);

/// A value for a specialisation constant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SpecValue {
    /// A `bool` constant (32-bit in SPIR-V).
    Bool(bool),
    /// A `uint` constant.
    U32(u32),
}

impl SpecValue {
    /// The 32-bit value Vulkan receives.
    pub(crate) fn bits(self) -> u32 {
        match self {
            SpecValue::Bool(b) => u32::from(b),
            SpecValue::U32(v) => v,
        }
    }
}

/// The constant ids of `spec`, looked up by name in the shader's reflection; a name the shader
/// does not declare, or a value of the wrong type, is an error naming the shader and the constant.
fn spec_ids(info: &ShaderInterface, spec: &[Spec]) -> Result<Vec<u32>, GpuError> {
    let err = |message: String| GpuError::Reflection { shader: info.name.clone(), message };
    spec.iter()
        .map(|(name, value)| {
            let Some(c) = info.spec_constants.iter().find(|c| c.name == *name) else {
                let names: Vec<&str> = info.spec_constants.iter().map(|c| c.name.as_str()).collect();
                return Err(err(format!(
                    "no specialisation constant named `{name}` (it has: {})",
                    if names.is_empty() { "none".to_owned() } else { names.join(", ") }
                )));
            };
            if c.boolean != matches!(value, SpecValue::Bool(_)) {
                let want = if c.boolean { "a bool" } else { "an integer" };
                return Err(err(format!(
                    "specialisation constant `{name}` (id {}) is {want}, given {value:?}",
                    c.id
                )));
            }
            Ok(c.id)
        })
        .collect()
}

/// A compute pipeline with its descriptor set layout and pipeline layout.
pub struct ComputePipeline {
    device: Arc<DeviceShared>,
    /// The reflected interface of its shader.
    pub info: ShaderInterface,
    pub(crate) set_layout: vk::DescriptorSetLayout,
    pub(crate) layout: vk::PipelineLayout,
    pub(crate) raw: vk::Pipeline,
}

impl ComputePipeline {
    /// The pipeline of the embedded shader `name`: its interface reflected from the plain module
    /// at build time, created from the optimised one (see [`shader_code`]).
    pub(crate) fn new(device: Arc<DeviceShared>, name: &str, spec: &[Spec]) -> Result<Self, GpuError> {
        Self::from_modules(device, shader_interface(name)?, shader_code(name)?, spec)
    }

    /// A pipeline of the module `code`, whose interface is `info` (reflected from that module,
    /// or from the plain twin it was optimised from).
    // One sequence on purpose: each Vulkan object is created only once the ones before it exist,
    // and a failure destroys exactly those, in reverse.
    pub(crate) fn from_modules(
        device: Arc<DeviceShared>,
        info: ShaderInterface,
        code: &[u8],
        spec: &[Spec],
    ) -> Result<Self, GpuError> {
        let name = info.name.clone();
        let name = name.as_str();
        if let Some(b) = info.bindings.iter().find(|b| b.set != 0) {
            return Err(GpuError::Reflection {
                shader: name.to_owned(),
                message: format!("binding {:?} is in set {}; beamseg uses set 0 only", b.name, b.set),
            });
        }
        let ids = spec_ids(&info, spec)?;
        let layout_bindings: Vec<_> = info
            .bindings
            .iter()
            .map(|b| {
                vk::DescriptorSetLayoutBinding::default()
                    .binding(b.binding)
                    .descriptor_type(descriptor_type(b.kind))
                    .descriptor_count(1)
                    .stage_flags(vk::ShaderStageFlags::COMPUTE)
            })
            .collect();
        let words = ash::util::read_spv(&mut std::io::Cursor::new(code)).map_err(|e| {
            GpuError::Reflection { shader: name.to_owned(), message: format!("not SPIR-V words: {e}") }
        })?;
        let push_ranges = [vk::PushConstantRange::default()
            .stage_flags(vk::ShaderStageFlags::COMPUTE)
            .offset(0)
            .size(info.push_constant_size)];
        let push_ranges: &[vk::PushConstantRange] =
            if info.push_constant_size > 0 { &push_ranges } else { &[] };
        let entries: Vec<_> = ids
            .iter()
            .enumerate()
            .map(|(i, id)| vk::SpecializationMapEntry { constant_id: *id, offset: 4 * i as u32, size: 4 })
            .collect();
        let data: Vec<u32> = spec.iter().map(|(_, v)| v.bits()).collect();
        let spec_info =
            vk::SpecializationInfo::default().map_entries(&entries).data(bytemuck::cast_slice(&data));
        let d = &device.device;
        // SAFETY: create infos reference locals that outlive the calls; partial objects are
        // destroyed on error paths.
        unsafe {
            let set_layout = d
                .create_descriptor_set_layout(
                    &vk::DescriptorSetLayoutCreateInfo::default().bindings(&layout_bindings),
                    None,
                )
                .vk("vkCreateDescriptorSetLayout")?;
            let set_layouts = [set_layout];
            let layout = match d.create_pipeline_layout(
                &vk::PipelineLayoutCreateInfo::default()
                    .set_layouts(&set_layouts)
                    .push_constant_ranges(push_ranges),
                None,
            ) {
                Ok(l) => l,
                Err(result) => {
                    d.destroy_descriptor_set_layout(set_layout, None);
                    return Err(GpuError::Vulkan { call: "vkCreatePipelineLayout", result });
                }
            };
            let module =
                match d.create_shader_module(&vk::ShaderModuleCreateInfo::default().code(&words), None) {
                    Ok(m) => m,
                    Err(result) => {
                        d.destroy_pipeline_layout(layout, None);
                        d.destroy_descriptor_set_layout(set_layout, None);
                        return Err(GpuError::Vulkan { call: "vkCreateShaderModule", result });
                    }
                };
            let mut stage = vk::PipelineShaderStageCreateInfo::default()
                .stage(vk::ShaderStageFlags::COMPUTE)
                .module(module)
                .name(c"main");
            if !spec.is_empty() {
                stage = stage.specialization_info(&spec_info);
            }
            let create = [vk::ComputePipelineCreateInfo::default().stage(stage).layout(layout)];
            let result = d.create_compute_pipelines(vk::PipelineCache::null(), &create, None);
            d.destroy_shader_module(module, None);
            let raw = match result {
                Ok(p) => p[0],
                Err((_, result)) => {
                    d.destroy_pipeline_layout(layout, None);
                    d.destroy_descriptor_set_layout(set_layout, None);
                    return Err(GpuError::Vulkan { call: "vkCreateComputePipelines", result });
                }
            };
            device.set_name(raw, name);
            Ok(Self { device, info, set_layout, layout, raw })
        }
    }

    /// Number of workgroups needed to cover `threads` invocations in each dimension.
    pub fn groups_for(&self, threads: [u32; 3]) -> [u32; 3] {
        let wg = self.info.workgroup_size;
        [0, 1, 2].map(|i| threads[i].div_ceil(wg[i].max(1)))
    }
}

pub(crate) fn descriptor_type(kind: BindingKind) -> vk::DescriptorType {
    match kind {
        BindingKind::Uniform => vk::DescriptorType::UNIFORM_BUFFER,
        BindingKind::Storage { .. } => vk::DescriptorType::STORAGE_BUFFER,
        BindingKind::TexelImage => vk::DescriptorType::STORAGE_IMAGE,
    }
}

impl Drop for ComputePipeline {
    fn drop(&mut self) {
        // SAFETY: submissions are always waited for, so the pipeline is idle.
        unsafe {
            self.device.device.destroy_pipeline(self.raw, None);
            self.device.device.destroy_pipeline_layout(self.layout, None);
            self.device.device.destroy_descriptor_set_layout(self.set_layout, None);
        }
    }
}
