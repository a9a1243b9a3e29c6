//! Vulkan entry, instance and the validation-layer messenger.

use super::error::{GpuError, VkContext};
use ash::{ext::debug_utils, vk};
use std::ffi::{c_void, CStr};
use std::sync::{Arc, Mutex};

const VALIDATION_LAYER: &CStr = c"VK_LAYER_KHRONOS_validation";

/// Validation messages of severity warning or error, collected for tests to check.
pub type MessageLog = Arc<Mutex<Vec<String>>>;

/// The instance and, when validating, its debug messenger; destroyed in that reverse order.
pub(crate) struct Instance {
    /// Keeps the loader library loaded while the instance exists.
    _entry: ash::Entry,
    pub raw: ash::Instance,
    debug: Option<(debug_utils::Instance, vk::DebugUtilsMessengerEXT)>,
    /// Keeps the pointer handed to the messenger alive as long as the messenger.
    _log_box: Option<Box<MessageLog>>,
    pub log: MessageLog,
}

impl Instance {
    pub fn new(validation: bool) -> Result<Self, GpuError> {
        // SAFETY: loading the system loader library; failure is reported, not assumed away.
        let entry = unsafe { ash::Entry::load() }.map_err(|e| GpuError::NoLoader(e.to_string()))?;
        let app = vk::ApplicationInfo::default()
            .application_name(c"beamseg")
            .engine_name(c"beamseg")
            .api_version(vk::API_VERSION_1_2);
        let mut layers = Vec::new();
        let mut extensions = Vec::new();
        if validation {
            // SAFETY: plain enumeration with a valid entry.
            let available = unsafe { entry.enumerate_instance_layer_properties() }
                .vk("vkEnumerateInstanceLayerProperties")?;
            let present =
                available.iter().any(|l| l.layer_name_as_c_str().is_ok_and(|n| n == VALIDATION_LAYER));
            if !present {
                return Err(GpuError::NoValidationLayer);
            }
            layers.push(VALIDATION_LAYER.as_ptr());
            extensions.push(debug_utils::NAME.as_ptr());
        }
        let log: MessageLog = Arc::new(Mutex::new(Vec::new()));
        let log_box = validation.then(|| Box::new(log.clone()));
        let mut messenger_info = log_box.as_ref().map(|b| {
            vk::DebugUtilsMessengerCreateInfoEXT::default()
                .message_severity(
                    vk::DebugUtilsMessageSeverityFlagsEXT::ERROR
                        | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING
                        | vk::DebugUtilsMessageSeverityFlagsEXT::INFO,
                )
                .message_type(
                    vk::DebugUtilsMessageTypeFlagsEXT::GENERAL
                        | vk::DebugUtilsMessageTypeFlagsEXT::VALIDATION
                        | vk::DebugUtilsMessageTypeFlagsEXT::PERFORMANCE,
                )
                .pfn_user_callback(Some(messenger_callback))
                .user_data(&**b as *const MessageLog as *mut c_void)
        });
        let mut info = vk::InstanceCreateInfo::default()
            .application_info(&app)
            .enabled_layer_names(&layers)
            .enabled_extension_names(&extensions);
        if let Some(m) = messenger_info.as_mut() {
            // Chained so that messages from vkCreateInstance/vkDestroyInstance are caught too.
            info = info.push_next(m);
        }
        // SAFETY: all pointers in `info` outlive the call.
        let raw = unsafe { entry.create_instance(&info, None) }.map_err(|result| match result {
            vk::Result::ERROR_INCOMPATIBLE_DRIVER => {
                GpuError::NoDevice(format!(" (no Vulkan driver installed{})", driver_override()))
            }
            // The loader answers an unreadable driver manifest this way too.
            vk::Result::ERROR_OUT_OF_HOST_MEMORY | vk::Result::ERROR_INITIALIZATION_FAILED
                if !driver_override().is_empty() =>
            {
                GpuError::NoDevice(format!(
                    " (the Vulkan loader could not start a driver{})",
                    driver_override()
                ))
            }
            result => GpuError::Vulkan { call: "vkCreateInstance", result },
        })?;
        let debug = match messenger_info {
            Some(m) => {
                let loader = debug_utils::Instance::new(&entry, &raw);
                // SAFETY: the user-data box lives in `Self` as long as the messenger.
                match unsafe { loader.create_debug_utils_messenger(&m, None) } {
                    Ok(messenger) => Some((loader, messenger)),
                    Err(result) => {
                        // SAFETY: nothing was created from the instance yet.
                        unsafe { raw.destroy_instance(None) };
                        return Err(GpuError::Vulkan { call: "vkCreateDebugUtilsMessengerEXT", result });
                    }
                }
            }
            None => None,
        };
        Ok(Self { _entry: entry, raw, debug, _log_box: log_box, log })
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: every child object (the device) holds this instance alive and is gone by now.
        unsafe {
            if let Some((loader, messenger)) = self.debug.take() {
                loader.destroy_debug_utils_messenger(messenger, None);
            }
            self.raw.destroy_instance(None);
        }
    }
}

/// Routes layer messages through `log` and records warnings and errors in the [`MessageLog`].
unsafe extern "system" fn messenger_callback(
    severity: vk::DebugUtilsMessageSeverityFlagsEXT,
    _types: vk::DebugUtilsMessageTypeFlagsEXT,
    data: *const vk::DebugUtilsMessengerCallbackDataEXT<'_>,
    user: *mut c_void,
) -> vk::Bool32 {
    // SAFETY: the layer passes valid callback data; `user` is the boxed log set at creation.
    let message = unsafe {
        if data.is_null() || (*data).p_message.is_null() {
            String::from("(no message)")
        } else {
            CStr::from_ptr((*data).p_message).to_string_lossy().into_owned()
        }
    };
    if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::ERROR) {
        log::error!("vulkan: {message}");
    } else if severity.contains(vk::DebugUtilsMessageSeverityFlagsEXT::WARNING) {
        log::warn!("vulkan: {message}");
    } else {
        log::debug!("vulkan: {message}");
    }
    let serious = severity.intersects(
        vk::DebugUtilsMessageSeverityFlagsEXT::ERROR | vk::DebugUtilsMessageSeverityFlagsEXT::WARNING,
    );
    if serious && !user.is_null() {
        // SAFETY: see above.
        let log = unsafe { &*(user as *const MessageLog) };
        if let Ok(mut v) = log.lock() {
            v.push(message);
        }
    }
    vk::FALSE
}

/// `: VK_ICD_FILENAMES=... is set; check that file` where the user chose the driver manifest
/// (a wrong or garbage manifest makes the loader fail with unrelated-looking results), else "".
fn driver_override() -> String {
    ["VK_ICD_FILENAMES", "VK_DRIVER_FILES"]
        .iter()
        .find_map(|k| {
            std::env::var(k)
                .ok()
                .map(|v| format!("; {k}={v} is set: check that the file is a Vulkan driver manifest"))
        })
        .unwrap_or_default()
}
