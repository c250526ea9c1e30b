//! The ROS 2 message definitions (`ros2msg`) and the little-endian CDR
//! encoding of the messages gearbounce writes to MCAP files, and a reader
//! for them. Foxglove and rerun decode these messages by reflection on the
//! definitions.

/// `std_msgs/msg/Float64MultiArray`.
pub const FLOAT64_MULTI_ARRAY: &str = "std_msgs/msg/Float64MultiArray";
/// `std_msgs/msg/Float32MultiArray`.
pub const FLOAT32_MULTI_ARRAY: &str = "std_msgs/msg/Float32MultiArray";
/// `std_msgs/msg/String`.
pub const STRING: &str = "std_msgs/msg/String";
/// `rcl_interfaces/msg/Log`.
pub const LOG: &str = "rcl_interfaces/msg/Log";
/// `gearbounce_msgs/msg/SweepPoint`: one point of a sweep.
pub const SWEEP_POINT: &str = "gearbounce_msgs/msg/SweepPoint";
/// The definition of [`SWEEP_POINT`].
pub const SWEEP_POINT_SCHEMA: &str = "float64 mesh_frequency_hz\nfloat64 mean_load_n\nstring direction\nfloat64 max_contact_force_n\nfloat64 dynamic_factor\nfloat64 pinion_bearing_force_pp_n\nfloat64 loss_of_contact_fraction\nuint32 loss_of_contact_events\nbool settled\nuint32 meshes_run\n";
/// Log levels of `rcl_interfaces/msg/Log`.
pub mod level {
    /// Debug (the back flanks part).
    pub const DEBUG: u8 = 10;
    /// Information (contact returns).
    pub const INFO: u8 = 20;
    /// Warning (contact lost).
    pub const WARN: u8 = 30;
    /// Error (a back-flank impact).
    pub const ERROR: u8 = 40;
}

/// The `rcl_interfaces/msg/Log` level of an event log entry in the MCAP
/// log: a loss of contact warns, a back-flank impact is an error, the
/// returns are information and debug.
pub fn ros_level(kind: crate::schema::events::EventKind) -> u8 {
    use crate::schema::events::EventKind;
    match kind {
        EventKind::LossOfContact => level::WARN,
        EventKind::BackFlankImpact => level::ERROR,
        EventKind::BackFlankRelease => level::DEBUG,
        _ => level::INFO,
    }
}

const SEPARATOR: &str =
    "================================================================================\n";

const LAYOUT: &str = "MultiArrayDimension[] dim\nuint32 data_offset\n";
const DIMENSION: &str = "string label\nuint32 size\nuint32 stride\n";

/// The definition of `std_msgs/msg/Float{32,64}MultiArray` with elements
/// of type `element`.
pub(crate) fn multi_array_schema(element: &str) -> String {
    format!(
        "std_msgs/MultiArrayLayout layout\n{element}[] data\n{SEPARATOR}MSG: std_msgs/MultiArrayLayout\n{LAYOUT}{SEPARATOR}MSG: std_msgs/MultiArrayDimension\n{DIMENSION}"
    )
}

/// The definition of `rcl_interfaces/msg/Log`.
pub(crate) const LOG_SCHEMA: &str = "byte DEBUG=10\nbyte INFO=20\nbyte WARN=30\nbyte ERROR=40\nbyte FATAL=50\nbuiltin_interfaces/Time stamp\nuint8 level\nstring name\nstring msg\nstring file\nstring function\nuint32 line\n================================================================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";

/// A little-endian CDR writer (alignment counted from after the 4-byte
/// encapsulation header).
pub(crate) struct Cdr {
    buf: Vec<u8>,
}

impl Cdr {
    /// Starts a message with the CDR little-endian header.
    pub fn new() -> Cdr {
        Cdr {
            buf: vec![0, 1, 0, 0],
        }
    }
    /// Empties the message back to its header, keeping the memory.
    pub fn clear(&mut self) {
        self.buf.truncate(4);
    }
    /// Length of the message so far (bytes, header included).
    pub fn len(&self) -> usize {
        self.buf.len()
    }
    fn align(&mut self, n: usize) {
        while (self.buf.len() - 4) % n != 0 {
            self.buf.push(0);
        }
    }
    /// A `uint8`.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// A `uint32`.
    pub fn u32(&mut self, v: u32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// An `int32`.
    pub fn i32(&mut self, v: i32) {
        self.align(4);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A `float64`.
    pub fn f64(&mut self, v: f64) {
        self.align(8);
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A `string`: length with the terminating NUL, bytes, NUL.
    pub fn string(&mut self, s: &str) {
        self.u32(s.len() as u32 + 1);
        self.buf.extend_from_slice(s.as_bytes());
        self.buf.push(0);
    }
    /// A `float64[]`.
    pub fn f64s(&mut self, v: &[f64]) {
        self.u32(v.len() as u32);
        if !v.is_empty() {
            self.align(8);
        }
        let start = self.buf.len();
        self.buf.resize(start + 8 * v.len(), 0);
        for (out, x) in self.buf[start..].chunks_exact_mut(8).zip(v) {
            out.copy_from_slice(&x.to_le_bytes());
        }
    }
    /// A `float32[]`.
    pub fn f32s(&mut self, v: &[f32]) {
        self.u32(v.len() as u32);
        let start = self.buf.len();
        self.buf.resize(start + 4 * v.len(), 0);
        for (out, x) in self.buf[start..].chunks_exact_mut(4).zip(v) {
            out.copy_from_slice(&x.to_le_bytes());
        }
    }
    /// A `std_msgs/MultiArrayLayout` with the given (label, size) dims.
    pub fn layout(&mut self, dims: &[(&str, u32)]) {
        self.u32(dims.len() as u32);
        let mut stride: u32 = dims.iter().map(|d| d.1).product();
        for (label, size) in dims {
            self.string(label);
            self.u32(*size);
            self.u32(stride);
            stride /= (*size).max(1);
        }
        self.u32(0);
    }
    /// The encoded bytes.
    pub fn bytes(&self) -> &[u8] {
        &self.buf
    }
}

/// A little-endian CDR reader for the messages this module writes.
pub(crate) struct CdrReader<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> CdrReader<'a> {
    /// Reads past the 4-byte header; `None` if it is not little-endian CDR.
    pub fn new(buf: &'a [u8]) -> Option<CdrReader<'a>> {
        (buf.len() >= 4 && buf[1] == 1).then_some(CdrReader { buf, pos: 4 })
    }
    fn align(&mut self, n: usize) {
        while (self.pos - 4) % n != 0 {
            self.pos += 1;
        }
    }
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let s = self.buf.get(self.pos..self.pos + n)?;
        self.pos += n;
        Some(s)
    }
    /// A `uint8`.
    pub fn u8(&mut self) -> Option<u8> {
        Some(self.take(1)?[0])
    }
    /// A `uint32`.
    pub fn u32(&mut self) -> Option<u32> {
        self.align(4);
        Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
    }
    /// A `string`.
    pub fn string(&mut self) -> Option<String> {
        let n = self.u32()? as usize;
        let s = self.take(n)?;
        Some(String::from_utf8_lossy(&s[..n.saturating_sub(1)]).into_owned())
    }
    /// A `MultiArrayLayout`: the (label, size) dims.
    pub fn layout(&mut self) -> Option<Vec<(String, u32)>> {
        let n = self.u32()?;
        let mut dims = Vec::new();
        for _ in 0..n {
            let label = self.string()?;
            let size = self.u32()?;
            let _stride = self.u32()?;
            dims.push((label, size));
        }
        let _offset = self.u32()?;
        Some(dims)
    }
    /// A `float64[]`.
    pub fn f64s(&mut self) -> Option<Vec<f64>> {
        let n = self.u32()? as usize;
        if n > 0 {
            self.align(8);
        }
        let bytes = self.take(n * 8)?;
        Some(
            bytes
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8])))
                .collect(),
        )
    }
    /// A `float32[]`.
    pub fn f32s(&mut self) -> Option<Vec<f32>> {
        let n = self.u32()? as usize;
        let bytes = self.take(n * 4)?;
        Some(
            bytes
                .chunks_exact(4)
                .map(|c| f32::from_le_bytes(c.try_into().unwrap_or([0; 4])))
                .collect(),
        )
    }
}
