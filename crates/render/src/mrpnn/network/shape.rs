//! The network's shapes: how the generated code reads its weights (from uniform buffers,
//! across the lanes of a subgroup, from textures; in f32 or f16), each compiled as a generated
//! module of its own, and which one a device gets.

/// How the generated code reads the weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shape {
    /// Each of the 8 lanes of a subgroup reads a different weight `vec4`, and every lane takes
    /// each from its lane by `subgroupBroadcast`. For lavapipe: it reads a uniform at a constant
    /// offset once for all SIMD lanes but at any other offset (a loop's) once per lane, so a plain
    /// load in a loop fetches 8 copies of one weight; this way all 8 are useful. Needs subgroups
    /// of exactly 8 lanes in local-index order. Off, every lane reads every weight itself (a
    /// broadcast from the constant cache on GPUs).
    pub lanes: bool,
    /// The weights in 1D `rgba32f` textures instead of uniform buffers (lavapipe fetches a texel
    /// per lane with vector loads; a uniform at a varying offset, with a scalar load per lane and
    /// component).
    pub texture: bool,
    /// The three streams' code written out three times (every descriptor value read once, into
    /// a register, and every weight offset constant) instead of a loop over the streams.
    pub streams_unrolled: bool,
    /// Weights and activations in f16 (`enable f16;`, the adapter's `SHADER_F16`): each
    /// row's products accumulated in f16 `vec4`s, their sum, the bias and the activation
    /// function in f32, the descriptor's pooling in f32, and the output layer in f32 from
    /// hi + lo f16 pairs of its weights (see `SPLIT_IN_F16`). Uniform weights become
    /// a storage buffer of `vec4<f16>` (a uniform array's stride must be 16 bytes) or
    /// `rgba16float` textures.
    pub half: bool,
}

/// The shapes the renderer compiles, each a generated module (see [`crate::wgsl`]).
pub const SHAPES: [(&str, Shape); 5] = [
    ("generated/network", Shape::PLAIN),
    (
        "generated/network_lanes",
        Shape {
            lanes: true,
            ..Shape::PLAIN
        },
    ),
    ("generated/network_textures", Shape::TEXTURES),
    (
        "generated/network_half",
        Shape {
            half: true,
            ..Shape::PLAIN
        },
    ),
    (
        "generated/network_textures_half",
        Shape {
            half: true,
            ..Shape::TEXTURES
        },
    ),
];

/// Lanes per subgroup the `lanes` shape is written for.
pub const LANES: u32 = 8;

impl Shape {
    /// Every lane reads every weight from uniform buffers, in f32 (GPUs).
    pub const PLAIN: Shape = Shape {
        lanes: false,
        texture: false,
        streams_unrolled: false,
        half: false,
    };

    /// Weights fetched from textures across the lanes of a subgroup, streams unrolled, f32
    /// (lavapipe).
    pub const TEXTURES: Shape = Shape {
        lanes: true,
        texture: true,
        streams_unrolled: true,
        half: false,
    };

    /// The f32 shape for a device: [`Shape::TEXTURES`] where it has subgroups of exactly
    /// [`LANES`] on a CPU (lavapipe), [`Shape::PLAIN`] on a GPU.
    pub fn for_device(info: &wgpu::AdapterInfo, features: wgpu::Features) -> Shape {
        let lanes = info.device_type == wgpu::DeviceType::Cpu
            && features.contains(wgpu::Features::SUBGROUP)
            && info.subgroup_min_size == LANES
            && info.subgroup_max_size == LANES;
        if lanes { Shape::TEXTURES } else { Shape::PLAIN }
    }

    /// This shape in f16 (`half`) or f32.
    pub fn with_half(self, half: bool) -> Shape {
        Shape { half, ..self }
    }

    /// The generated module of this shape.
    pub fn module(self) -> &'static str {
        SHAPES
            .iter()
            .find(|(_, s)| *s == self)
            .map(|(m, _)| *m)
            .unwrap_or_else(|| panic!("no module is generated for {self:?}"))
    }

    /// The shape of generated module `module`, if it is one.
    pub fn of_module(module: &str) -> Option<Shape> {
        SHAPES.iter().find(|(m, _)| *m == module).map(|(_, s)| *s)
    }

    /// The activations' WGSL type.
    pub(crate) fn vec4(self) -> &'static str {
        if self.half { "vec4<f16>" } else { "vec4<f32>" }
    }

    /// A WGSL literal of the activations' scalar type.
    pub(crate) fn literal(self, v: &str) -> String {
        format!("{v}{}", if self.half { "h" } else { "f" })
    }

    /// `e` (an f32 `vec4` expression) as an activation.
    pub(crate) fn to_act(self, e: &str) -> String {
        if self.half {
            format!("vec4<f16>({e})")
        } else {
            e.to_string()
        }
    }
}
