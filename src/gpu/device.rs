//! Which physical device to use, and what `beamseg info` says about it.

use super::context::DeviceInfo;
use super::error::{GpuError, VkContext};
use ash::vk;

/// A physical device with a compute queue family.
pub(crate) struct Candidate {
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
pub(crate) fn choose_device(inst: &ash::Instance, want: Option<&str>) -> Result<Candidate, GpuError> {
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
