//! Errors of the Vulkan layer.

use ash::vk;

/// What went wrong talking to Vulkan.
///
/// VkResults are kept as they are (`Vulkan`) with the call that returned them; the other variants
/// are the conditions a user can act on (install a package, pick another device).
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// The Vulkan loader library could not be loaded.
    #[error("cannot load the Vulkan loader (libvulkan.so.1): {0}. Install the Debian packages `libvulkan1` and `mesa-vulkan-drivers` (lavapipe, a CPU Vulkan driver)")]
    NoLoader(String),
    /// No usable Vulkan device was found.
    #[error("no Vulkan 1.1+ device with a compute queue found{0}. Install `mesa-vulkan-drivers` for lavapipe, a CPU Vulkan driver")]
    NoDevice(String),
    /// A device was requested by name but none matched.
    #[error("no Vulkan device name contains {wanted:?}; available: {available}")]
    DeviceNotFound {
        /// The substring asked for.
        wanted: String,
        /// Names of the devices present.
        available: String,
    },
    /// The validation layer was requested but is not installed.
    #[error("BEAMSEG_VALIDATION=1 but VK_LAYER_KHRONOS_validation is not installed: install the Debian package `vulkan-validationlayers`")]
    NoValidationLayer,
    /// A Vulkan call failed.
    #[error("{call} failed: {result}")]
    Vulkan {
        /// The Vulkan function that failed.
        call: &'static str,
        /// Its result code.
        result: vk::Result,
    },
    /// No memory type fits a buffer.
    #[error("no host-visible memory type for a buffer of {0} bytes")]
    NoMemoryType(u64),
    /// A buffer is larger than the device allows.
    #[error("buffer {name:?} needs {size} bytes, more than the device's limit of {limit} bytes")]
    BufferTooLarge {
        /// Debug name of the buffer.
        name: String,
        /// Requested size.
        size: u64,
        /// The device limit that was exceeded.
        limit: u64,
    },
    /// A shader name is not among the compiled shaders.
    #[error("unknown shader {0:?}")]
    UnknownShader(String),
    /// naga could not parse, validate or reflect a shader.
    #[error("shader {shader}: {message}")]
    Reflection {
        /// Shader name.
        shader: String,
        /// What naga reported.
        message: String,
    },
    /// A pass was given buffers or push constants that do not fit the shader's interface.
    #[error("pass {pass:?}: {message}")]
    Interface {
        /// Pass (shader) name.
        pass: String,
        /// What does not fit.
        message: String,
    },
}

/// Attaches the name of the Vulkan call to a `vk::Result`.
pub(crate) trait VkContext<T> {
    /// Maps a Vulkan error to [`GpuError::Vulkan`] naming `call`.
    fn vk(self, call: &'static str) -> Result<T, GpuError>;
}

impl<T> VkContext<T> for Result<T, vk::Result> {
    fn vk(self, call: &'static str) -> Result<T, GpuError> {
        self.map_err(|result| GpuError::Vulkan { call, result })
    }
}
