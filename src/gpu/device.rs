//! Which physical device to use, the logical device opened on it (the handle every buffer and
//! pipeline keeps), and what `beamseg info` says about it.

use super::error::{GpuError, VkContext};
use super::instance::Instance;
use super::pool::BufferPool;
use ash::vk;
use std::sync::Arc;

/// What `beamseg info` reports about the device in use.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DeviceInfo {
    /// Device name, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
    pub name: String,
    /// Device type: discrete, integrated, virtual, cpu or other.
    pub device_type: String,
    /// Driver name and info string.
    pub driver: String,
    /// Vulkan API version the device supports.
    pub api_version: String,
    /// maxStorageBufferRange.
    pub max_storage_buffer_range: u32,
    /// maxMemoryAllocationSize (Vulkan 1.1).
    pub max_memory_allocation_size: u64,
    /// maxComputeWorkGroupCount.
    pub max_compute_work_group_count: [u32; 3],
    /// maxPushConstantsSize.
    pub max_push_constants_size: u32,
    /// Nanoseconds per timestamp tick; `None` when the queue has no timestamps.
    pub timestamp_period_ns: Option<f32>,
    /// Whether the validation layer is on.
    pub validation: bool,
}

/// The device and everything that must outlive every buffer and pipeline.
pub(crate) struct DeviceShared {
    pub device: ash::Device,
    pub queue: vk::Queue,
    memory: vk::PhysicalDeviceMemoryProperties,
    pub max_buffer_size: u64,
    /// Most rows of a 2D image (`maxImageDimension2D`).
    pub max_image_rows: u32,
    debug: Option<ash::ext::debug_utils::Device>,
    /// Allocations of dropped buffers, for reuse.
    pub pool: std::sync::Mutex<BufferPool>,
    // Dropped after `device` is destroyed in `Drop`, so the instance outlives the device.
    pub(super) instance: Instance,
}

impl DeviceShared {
    /// A host-visible, coherent memory type allowed by `bits`, device-local if there is one.
    pub fn host_memory_type(&self, bits: u32) -> Option<u32> {
        let want = vk::MemoryPropertyFlags::HOST_VISIBLE | vk::MemoryPropertyFlags::HOST_COHERENT;
        let types = &self.memory.memory_types[..self.memory.memory_type_count as usize];
        let ok = |i: usize, flags: vk::MemoryPropertyFlags| {
            bits & (1 << i) != 0 && types[i].property_flags.contains(flags)
        };
        (0..types.len())
            .find(|&i| ok(i, want | vk::MemoryPropertyFlags::DEVICE_LOCAL))
            .or_else(|| (0..types.len()).find(|&i| ok(i, want)))
            .map(|i| i as u32)
    }

    /// A memory type allowed by `bits` for an image the GPU alone uses: device-local if there is
    /// one, else any.
    pub fn image_memory_type(&self, bits: u32) -> Option<u32> {
        let types = &self.memory.memory_types[..self.memory.memory_type_count as usize];
        let allowed = |i: &usize| bits & (1 << i) != 0;
        (0..types.len())
            .filter(allowed)
            .find(|&i| types[i].property_flags.contains(vk::MemoryPropertyFlags::DEVICE_LOCAL))
            .or_else(|| (0..types.len()).find(allowed))
            .map(|i| i as u32)
    }

    /// Gives a Vulkan object a debug name (only when validating; names show up in messages).
    pub fn set_name<H: vk::Handle>(&self, handle: H, name: &str) {
        let (Some(debug), Ok(cname)) = (&self.debug, std::ffi::CString::new(name)) else { return };
        let info = vk::DebugUtilsObjectNameInfoEXT::default().object_handle(handle).object_name(&cname);
        // SAFETY: valid handle of this device; naming failure is harmless.
        let _ = unsafe { debug.set_debug_utils_object_name(&info) };
    }
}

impl Drop for DeviceShared {
    fn drop(&mut self) {
        if let Ok(mut pool) = self.pool.lock() {
            pool.free_all(&self.device);
        }
        // SAFETY: every buffer and pipeline holds an Arc of this, so none is left.
        unsafe {
            let _ = self.device.device_wait_idle();
            self.device.destroy_device(None);
        }
    }
}

impl DeviceShared {
    /// Opens the device that `want` names (see [`choose_device`]) on `instance`, with one compute
    /// queue: the device, what it is, and the queue's family.
    pub(crate) fn open(
        instance: Instance,
        want: Option<&str>,
        validation: bool,
    ) -> Result<(Arc<DeviceShared>, DeviceInfo, u32), GpuError> {
        let chosen = choose_device(&instance.raw, want)?;
        let inst = &instance.raw;
        let family = chosen.family;
        let priorities = [1.0f32];
        let queue_info =
            [vk::DeviceQueueCreateInfo::default().queue_family_index(family).queue_priorities(&priorities)];
        let device_info = vk::DeviceCreateInfo::default().queue_create_infos(&queue_info);
        // SAFETY: valid physical device and create info.
        let device =
            unsafe { inst.create_device(chosen.physical, &device_info, None) }.vk("vkCreateDevice")?;
        // SAFETY: family 0 queue 0 was requested above.
        let queue = unsafe { device.get_device_queue(family, 0) };
        let debug = validation.then(|| ash::ext::debug_utils::Device::new(inst, &device));
        let info = chosen.info(inst, validation);
        // SAFETY: valid physical device.
        let memory = unsafe { inst.get_physical_device_memory_properties(chosen.physical) };
        let max_buffer_size = u64::from(info.max_storage_buffer_range).min(info.max_memory_allocation_size);
        let max_image_rows = chosen.props.limits.max_image_dimension2_d;
        let shared = Arc::new(DeviceShared {
            device,
            queue,
            memory,
            max_buffer_size,
            max_image_rows,
            debug,
            pool: Default::default(),
            instance,
        });
        Ok((shared, info, family))
    }
}

/// A physical device with a compute queue family.
struct Candidate {
    /// The device.
    pub physical: vk::PhysicalDevice,
    props: vk::PhysicalDeviceProperties,
    name: String,
    /// Its first queue family with compute.
    pub family: u32,
    timestamp_bits: u32,
}

/// The device named by `want` (a case-insensitive substring), else a discrete GPU, an integrated
/// one, a virtual one, then a CPU device such as lavapipe, in that order. Devices below Vulkan 1.1
/// or without a compute queue are not candidates.
fn choose_device(inst: &ash::Instance, want: Option<&str>) -> Result<Candidate, GpuError> {
    // SAFETY: valid instance.
    let physicals = unsafe { inst.enumerate_physical_devices() }.vk("vkEnumeratePhysicalDevices")?;
    let mut candidates = Vec::new();
    for &pd in &physicals {
        // SAFETY: `pd` comes from this instance.
        let props = unsafe { inst.get_physical_device_properties(pd) };
        let name = props.device_name_as_c_str().map(|c| c.to_string_lossy().into_owned()).unwrap_or_default();
        // SAFETY: as above.
        let families = unsafe { inst.get_physical_device_queue_family_properties(pd) };
        let family = families.iter().position(|f| f.queue_flags.contains(vk::QueueFlags::COMPUTE));
        if props.api_version < vk::API_VERSION_1_1 {
            continue;
        }
        if let Some(family) = family {
            let timestamp_bits = families[family].timestamp_valid_bits;
            candidates.push(Candidate { physical: pd, props, name, family: family as u32, timestamp_bits });
        }
    }
    let chosen = match want {
        Some(want) => {
            let w = want.to_lowercase();
            candidates.iter().position(|c| c.name.to_lowercase().contains(&w)).ok_or_else(|| {
                let available = candidates.iter().map(|c| c.name.clone()).collect::<Vec<_>>().join(", ");
                GpuError::DeviceNotFound { wanted: want.to_owned(), available }
            })?
        }
        None => {
            if candidates.is_empty() {
                return Err(GpuError::NoDevice(String::new()));
            }
            let rank = |t: vk::PhysicalDeviceType| match t {
                vk::PhysicalDeviceType::DISCRETE_GPU => 0,
                vk::PhysicalDeviceType::INTEGRATED_GPU => 1,
                vk::PhysicalDeviceType::VIRTUAL_GPU => 2,
                vk::PhysicalDeviceType::CPU => 3,
                _ => 4,
            };
            (0..candidates.len()).min_by_key(|&i| rank(candidates[i].props.device_type)).unwrap_or(0)
        }
    };
    Ok(candidates.swap_remove(chosen))
}

impl Candidate {
    /// The device's name, driver, version and the limits beamseg uses.
    pub fn info(&self, inst: &ash::Instance, validation: bool) -> DeviceInfo {
        let mut maint3 = vk::PhysicalDeviceMaintenance3Properties::default();
        let mut driver = vk::PhysicalDeviceDriverProperties::default();
        let mut props2 =
            vk::PhysicalDeviceProperties2::default().push_next(&mut maint3).push_next(&mut driver);
        // SAFETY: valid physical device, chained structs live on the stack.
        unsafe { inst.get_physical_device_properties2(self.physical, &mut props2) };
        let text =
            |c: Result<&std::ffi::CStr, _>| c.map(|c| c.to_string_lossy().into_owned()).unwrap_or_default();
        let driver_text =
            format!("{} {}", text(driver.driver_name_as_c_str()), text(driver.driver_info_as_c_str()));
        let limits = self.props.limits;
        let v = self.props.api_version;
        DeviceInfo {
            name: self.name.clone(),
            device_type: match self.props.device_type {
                vk::PhysicalDeviceType::DISCRETE_GPU => "discrete",
                vk::PhysicalDeviceType::INTEGRATED_GPU => "integrated",
                vk::PhysicalDeviceType::VIRTUAL_GPU => "virtual",
                vk::PhysicalDeviceType::CPU => "cpu",
                _ => "other",
            }
            .into(),
            driver: driver_text.trim().to_owned(),
            api_version: format!(
                "{}.{}.{}",
                vk::api_version_major(v),
                vk::api_version_minor(v),
                vk::api_version_patch(v)
            ),
            max_storage_buffer_range: limits.max_storage_buffer_range,
            max_memory_allocation_size: maint3.max_memory_allocation_size,
            max_compute_work_group_count: limits.max_compute_work_group_count,
            max_push_constants_size: limits.max_push_constants_size,
            timestamp_period_ns: (self.timestamp_bits > 0 && limits.timestamp_period > 0.0)
                .then_some(limits.timestamp_period),
            validation,
        }
    }
}
