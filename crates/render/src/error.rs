/// Everything that can go wrong on the GPU side.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No Vulkan adapter matched (or none exists); says what was found and how to get one.
    #[error("no usable Vulkan adapter: {0}")]
    NoAdapter(String),
    /// The adapter lacks something the renderer needs.
    #[error("adapter {adapter:?} cannot run the renderer: {problem}")]
    Unsupported {
        /// The adapter's name.
        adapter: String,
        /// What is missing.
        problem: String,
    },
    /// wgpu refused an operation (a shader or pipeline error, a lost device, out of memory).
    #[error("GPU error: {0}")]
    Gpu(String),
    /// A parameter is out of its valid range; the message names it.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
}
