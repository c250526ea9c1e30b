//! The ROS 2 message definitions (`ros2msg`) and the little-endian CDR
//! encoding of the messages gearbounce writes to MCAP files, and a reader
//! for them. Foxglove and rerun decode these messages by reflection on the
//! definitions.

#[cfg(test)]
use std::collections::BTreeMap;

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
    /// A `string`: length with the terminating NUL, bytes, NUL. The
    /// strings gearbounce writes (names, JSON summaries) are far below the
    /// 4 GiB a CDR length can say.
    pub fn string(&mut self, s: &str) {
        self.u32((s.len() + 1) as u32);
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

    /// A whole `rcl_interfaces/msg/Log` message (after [`Cdr::clear`]): the
    /// stamp `time_ns` (ns), `level`, the logger `name` and the text `msg`;
    /// no file, function or line.
    pub fn log(&mut self, time_ns: u64, level: u8, name: &str, msg: &str) {
        self.clear();
        // A stamp's seconds are an int32 in ROS 2: simulated times are far
        // below 2³¹ s (68 years).
        self.i32(i32::try_from(time_ns / 1_000_000_000).unwrap_or(i32::MAX));
        self.u32((time_ns % 1_000_000_000) as u32);
        self.u8(level);
        self.string(name);
        self.string(msg);
        self.string("");
        self.string("");
        self.u32(0);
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

#[cfg(test)]
mod tests {
    use super::*;
    use re_ros_msg::deserialize::primitive_array::PrimitiveArray;
    use re_ros_msg::deserialize::{decode_message, MapResolver, Value};
    use re_ros_msg::MessageSchema;

    /// A message decoded by rerun's ROS 2 reflection decoder (the one its
    /// MCAP loader uses), from the definition text this module writes into
    /// every file: an independent reading of both the encoding and the
    /// definitions.
    fn reflected(name: &str, definition: &str, bytes: &[u8]) -> BTreeMap<String, Value> {
        let schema = MessageSchema::parse(name, definition).expect("the definition parses");
        let resolver = MapResolver::new(schema.dependencies.iter().map(|d| (d.name.clone(), d)));
        assert_eq!(&bytes[..4], &[0, 1, 0, 0], "little-endian CDR header");
        let mut reader = re_cdr::CdrReader::<re_cdr::LittleEndian>::new(&bytes[4..]);
        match decode_message(&mut reader, &schema.spec, &resolver).expect("decodes") {
            Value::Message(fields) => fields,
            other => panic!("not a message: {other:?}"),
        }
    }

    fn f64s(v: &Value) -> Vec<f64> {
        match v {
            Value::PrimitiveSeq(PrimitiveArray::F64(x)) => x.clone(),
            other => panic!("not a float64[]: {other:?}"),
        }
    }

    fn f32s(v: &Value) -> Vec<f32> {
        match v {
            Value::PrimitiveSeq(PrimitiveArray::F32(x)) => x.clone(),
            other => panic!("not a float32[]: {other:?}"),
        }
    }

    /// (label, size, stride) of each dimension of a decoded layout.
    fn dims(layout: &Value) -> Vec<(String, u32, u32)> {
        let Value::Message(l) = layout else {
            panic!("not a layout: {layout:?}")
        };
        let Value::Sequence(d) = &l["dim"] else {
            panic!("no dims: {l:?}")
        };
        d.iter()
            .map(|x| match x {
                Value::Message(m) => match (&m["label"], &m["size"], &m["stride"]) {
                    (Value::String(a), Value::U32(b), Value::U32(c)) => (a.clone(), *b, *c),
                    other => panic!("{other:?}"),
                },
                other => panic!("{other:?}"),
            })
            .collect()
    }

    #[test]
    fn a_one_value_array_is_laid_out_as_cdr_says() {
        let mut c = Cdr::new();
        c.layout(&[]);
        c.f64s(&[2.5]);
        let mut want = vec![0, 1, 0, 0];
        want.extend(0u32.to_le_bytes()); // no dimensions
        want.extend(0u32.to_le_bytes()); // data_offset
        want.extend(1u32.to_le_bytes()); // one value
        want.extend([0; 4]); // aligned to 8 from the end of the header
        want.extend(2.5f64.to_le_bytes());
        assert_eq!(c.bytes(), &want[..]);
        assert_eq!(c.len(), want.len());
        c.clear();
        assert_eq!(c.bytes(), &[0, 1, 0, 0]);
    }

    #[test]
    fn strings_carry_their_nul_and_align_what_follows() {
        let mut c = Cdr::new();
        c.string("ab");
        c.u32(7);
        let mut want = vec![0, 1, 0, 0];
        want.extend(3u32.to_le_bytes());
        want.extend(b"ab\0");
        want.push(0); // padding to the next 4
        want.extend(7u32.to_le_bytes());
        assert_eq!(c.bytes(), &want[..]);
    }

    #[test]
    fn what_the_writer_writes_the_reader_reads() {
        let mut c = Cdr::new();
        c.layout(&[("line", 4), ("slice", 21)]);
        let values: Vec<f32> = (0..84).map(|i| i as f32 * 0.25 - 3.0).collect();
        c.f32s(&values);
        let mut r = CdrReader::new(c.bytes()).expect("header");
        assert_eq!(
            r.layout(),
            Some(vec![("line".to_string(), 4), ("slice".to_string(), 21)])
        );
        assert_eq!(r.f32s(), Some(values));
        let mut c = Cdr::new();
        c.string("grüße");
        c.f64s(&[1.0, -0.0, f64::MAX]);
        c.u8(9);
        let mut r = CdrReader::new(c.bytes()).expect("header");
        assert_eq!(r.string().as_deref(), Some("grüße"));
        let back = r.f64s().expect("values");
        assert_eq!(back.len(), 3);
        assert_eq!(back[1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(r.u8(), Some(9));
        assert_eq!(r.u8(), None, "nothing past the end");
    }

    #[test]
    fn the_reader_refuses_truncated_and_big_endian_messages() {
        let mut c = Cdr::new();
        c.layout(&[]);
        c.f64s(&[1.0, 2.0]);
        let bytes = c.bytes();
        for cut in 4..bytes.len() {
            let mut r = CdrReader::new(&bytes[..cut]).expect("header");
            let read = r.layout().and_then(|_| r.f64s());
            assert_eq!(read, None, "cut at {cut}");
        }
        assert!(CdrReader::new(&[0, 0, 0, 0, 1]).is_none(), "big-endian CDR");
        assert!(CdrReader::new(&[0, 1]).is_none(), "no header");
        // A length far beyond the message is refused, not allocated.
        let mut c = Cdr::new();
        c.u32(u32::MAX);
        assert_eq!(CdrReader::new(c.bytes()).expect("header").f64s(), None);
    }

    #[test]
    fn rerun_reads_the_multi_arrays_by_their_definitions() {
        let mut c = Cdr::new();
        c.layout(&[]);
        c.f64s(&[3000.5]);
        let m = reflected(
            FLOAT64_MULTI_ARRAY,
            &multi_array_schema("float64"),
            c.bytes(),
        );
        assert_eq!(f64s(&m["data"]), vec![3000.5]);
        assert_eq!(dims(&m["layout"]), vec![]);
        let values: Vec<f32> = (0..84).map(|i| (i as f32).sin()).collect();
        c.clear();
        c.layout(&[("line", 4), ("slice", 21)]);
        c.f32s(&values);
        let m = reflected(
            FLOAT32_MULTI_ARRAY,
            &multi_array_schema("float32"),
            c.bytes(),
        );
        assert_eq!(f32s(&m["data"]), values);
        assert_eq!(
            dims(&m["layout"]),
            vec![("line".to_string(), 4, 84), ("slice".to_string(), 21, 21)]
        );
    }

    #[test]
    fn rerun_reads_the_log_string_and_sweep_point_messages() {
        let mut c = Cdr::new();
        c.log(5_250_000_001, level::WARN, "gearbounce", "contact lost");
        let m = reflected(LOG, LOG_SCHEMA, c.bytes());
        let Value::Message(stamp) = &m["stamp"] else {
            panic!("{m:?}")
        };
        assert!(matches!(stamp["sec"], Value::I32(5)), "{stamp:?}");
        assert!(
            matches!(stamp["nanosec"], Value::U32(250_000_001)),
            "{stamp:?}"
        );
        assert!(matches!(m["level"], Value::U8(30)), "{m:?}");
        assert!(matches!(&m["name"], Value::String(s) if s == "gearbounce"));
        assert!(matches!(&m["msg"], Value::String(s) if s == "contact lost"));
        assert!(matches!(m["line"], Value::U32(0)));
        c.clear();
        c.string("{\"kind\":\"run\"}");
        let m = reflected(STRING, "string data\n", c.bytes());
        assert!(matches!(&m["data"], Value::String(s) if s == "{\"kind\":\"run\"}"));
        c.clear();
        c.f64(800.0);
        c.f64(3000.0);
        c.string("up");
        c.f64(6071.5);
        c.f64(2.02);
        c.f64(120.25);
        c.f64(0.55);
        c.u32(17);
        c.u8(1);
        c.u32(40);
        let m = reflected(SWEEP_POINT, SWEEP_POINT_SCHEMA, c.bytes());
        assert!(matches!(m["mesh_frequency_hz"], Value::F64(x) if x == 800.0));
        assert!(matches!(&m["direction"], Value::String(s) if s == "up"));
        assert!(matches!(m["pinion_bearing_force_pp_n"], Value::F64(x) if x == 120.25));
        assert!(matches!(m["loss_of_contact_events"], Value::U32(17)));
        assert!(matches!(m["settled"], Value::Bool(true)), "{m:?}");
        assert!(matches!(m["meshes_run"], Value::U32(40)));
    }
}
