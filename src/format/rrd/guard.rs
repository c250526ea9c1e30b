//! The parts of the recording contract that depend on the rerun SDK's own
//! encodings, and would change with a rerun upgrade: the interference
//! tensors stored as half floats (written as whole Arrow columns, read back
//! from the union buffer), and the chunk manifest in a finished file's
//! footer, and the checks of a file's framing that keep a damaged file from
//! rerun's decoder (which allocates what the file claims before reading
//! it). Written for rerun 0.36; the 0.41 viewer reads what this writes
//! (checked in CI with its `rerun rrd verify`).

use std::collections::HashSet;
use std::sync::Arc;

use prost::Message as _;

use half::slice::HalfFloatSliceExt as _;
use rerun::dataframe::StoreKind;
use rerun::external::arrow::array::{
    Array as _, ArrayRef, AsArray as _, Float16Array, Float32Array, ListArray, UInt32Array,
};
use rerun::external::arrow::buffer::OffsetBuffer;
use rerun::external::arrow::datatypes::{DataType, UInt64Type};
use rerun::external::re_log_encoding::{RawRrdManifest, RrdManifest};
use rerun::external::re_sdk_types::datatypes::TensorBuffer;
use rerun::{SerializedComponentColumn, Tensor, TensorData};

/// The `Tensor:data` column of `n` instants of a lines × slices array,
/// built as arrow arrays in one go: the shape and dimension names repeated
/// from a one-row template, the values (line-major, `n · lines · slices` of
/// them, µm) stored as half floats: 11 significant bits, 0.008 µm steps at
/// 10 µm and 0.03 µm at 50 µm, which halves the largest part of the file.
pub(crate) fn tensor_column(
    lines: usize,
    slices: usize,
    values: Vec<f32>,
    n: usize,
) -> Result<SerializedComponentColumn, String> {
    use rerun::external::arrow::array::{new_empty_array, StructArray, UnionArray};
    let per = lines * slices;
    let mut halves = vec![half::f16::ZERO; values.len()];
    halves.convert_from_f32_slice(&values);
    let halves: ArrayRef = Arc::new(Float16Array::from(halves));
    let template = TensorData::new(
        vec![lines as u64, slices as u64],
        TensorBuffer::F16(vec![half::f16::ZERO; per].into()),
    )
    .with_dim_names(["line", "slice"]);
    let mut one = Tensor::update_fields()
        .with_many_data([template])
        .columns_of_unit_batches()
        .map_err(|e| e.to_string())?;
    let one = one.next().ok_or("no tensor column")?;
    let row = one
        .list_array
        .values()
        .as_struct_opt()
        .ok_or("tensor data is not a struct")?
        .clone();
    let (fields, columns, _) = row.into_parts();
    let zeros = UInt32Array::from(vec![0u32; n]);
    let take = |a: &ArrayRef| {
        rerun::external::arrow::compute::take(a.as_ref(), &zeros, None).map_err(|e| e.to_string())
    };
    let mut repeated: Vec<ArrayRef> = Vec::with_capacity(columns.len());
    for (i, c) in columns.iter().enumerate() {
        if i + 1 < columns.len() {
            repeated.push(take(c)?);
            continue;
        }
        // The value buffer: a dense union whose F16 child holds every instant.
        let u = c
            .as_any()
            .downcast_ref::<UnionArray>()
            .ok_or("tensor buffer is not a union")?;
        let f16_id = u.type_id(0);
        let DataType::Union(union_fields, _) = u.data_type() else {
            return Err("tensor buffer is not a union".into());
        };
        let mut children: Vec<ArrayRef> = Vec::new();
        for (id, field) in union_fields.iter() {
            if id == f16_id {
                let DataType::List(item) = field.data_type() else {
                    return Err("tensor F16 buffer is not a list".into());
                };
                let list = ListArray::try_new(
                    item.clone(),
                    OffsetBuffer::from_lengths(std::iter::repeat_n(per, n)),
                    halves.clone(),
                    None,
                )
                .map_err(|e| e.to_string())?;
                children.push(Arc::new(list));
            } else {
                children.push(new_empty_array(field.data_type()));
            }
        }
        let union = UnionArray::try_new(
            union_fields.clone(),
            vec![f16_id; n].into(),
            Some((0..n as i32).collect()),
            children,
        )
        .map_err(|e| e.to_string())?;
        repeated.push(Arc::new(union));
    }
    let data = StructArray::try_new(fields, repeated, None).map_err(|e| e.to_string())?;
    let DataType::List(item) = one.list_array.data_type() else {
        return Err("tensor column is not a list".into());
    };
    let list = ListArray::try_new(
        item.clone(),
        OffsetBuffer::from_lengths(std::iter::repeat_n(1, n)),
        Arc::new(data),
        None,
    )
    .map_err(|e| e.to_string())?;
    Ok(SerializedComponentColumn::new(list, one.descriptor))
}

/// The stream footer: one entry (start u64, length u64, CRC u32), then the
/// FourCC, the identifier and the entry count (u32), little-endian.
const FOOTER_ENTRY: usize = 20;
const FOOTER_FIXED: usize = 12;
const STREAM_FOOTER: usize = FOOTER_ENTRY + FOOTER_FIXED;

/// The little-endian u64 at `at` (the caller has checked the bounds).
fn le_u64(bytes: &[u8], at: usize) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&bytes[at..at + 8]);
    u64::from_le_bytes(a)
}

/// The span of the footer message, when `bytes` end in a stream footer
/// that rerun's footer reader can be given: `RRF2`, `FOOT`, one entry, and
/// that entry's span inside the file before the footer. rerun 0.36's
/// reader indexes the file with the span as found (and expects exactly one
/// entry), so a damaged or foreign file must be kept from it.
fn footer_span(bytes: &[u8]) -> Option<std::ops::Range<usize>> {
    let n = bytes.len();
    if n < STREAM_FOOTER {
        return None;
    }
    let fixed = &bytes[n - FOOTER_FIXED..];
    let count = u32::from_le_bytes([fixed[8], fixed[9], fixed[10], fixed[11]]);
    if &fixed[0..4] != b"RRF2" || &fixed[4..8] != b"FOOT" || count != 1 {
        return None;
    }
    let entry = n - STREAM_FOOTER;
    let (start, len) = (le_u64(bytes, entry), le_u64(bytes, entry + 8));
    let end = start.checked_add(len)?;
    (end <= entry as u64).then_some(start as usize..end as usize)
}

/// What the framing of an `.rrd` stream holds, as rerun 0.36's decoder
/// will walk it: its frames, each checked against the bytes there are.
#[derive(Debug, Default)]
pub(crate) struct Frames {
    /// Bytes from the start that frame soundly (the whole file when
    /// nothing is wrong): every message fits in the file, and every Arrow
    /// message's claimed decompressed size is one its compressed payload
    /// can have.
    pub sound_len: usize,
    /// The (start, length) spans of the Arrow message payloads in
    /// `sound_len`, the spans a chunk manifest may point at.
    pub arrow_payloads: HashSet<(u64, u64)>,
}

/// The stream header: `RRF2`, the version, the options.
const STREAM_HEADER: usize = 12;
/// A message header: kind (u64), payload length (u64).
const MESSAGE_HEADER: usize = 16;
/// The message kinds rerun 0.36 knows; any other number makes its decoder
/// look for a new stream header at that place.
const KIND_END: u64 = 0;
const KIND_ARROW: u64 = 2;
const KIND_LAST: u64 = 3;
/// LZ4's block format expands at most 255-fold (a run of one byte), so a
/// payload of `n` bytes decompresses to less than `255 n` bytes, plus a
/// little for the headers.
const LZ4_MAX_RATIO: u64 = 255;

/// Walks the frames of `bytes` as rerun's stream decoder will, stopping at
/// the first one that is cut short or claims more than the file can hold
/// (the decoder would allocate a message's length, or an Arrow payload's
/// decompressed size, before checking it against the data).
pub(crate) fn scan_frames(bytes: &bytes::Bytes) -> Frames {
    use rayon::prelude::*;
    let framed = walk_frames(bytes);
    // The Arrow payloads' checks (each decompressed and its IPC walked) are
    // most of the work, and independent: side by side, then cut at the
    // first one that fails, as a walk that checked each in turn would.
    let first_bad = framed.arrow.par_iter().position_first(|&(start, len, _)| {
        !arrow_payload_is_sound(bytes.slice(start..start + len as usize))
    });
    let cut = first_bad.unwrap_or(framed.arrow.len());
    Frames {
        sound_len: first_bad.map_or(framed.sound_len, |bad| framed.arrow[bad].2),
        arrow_payloads: framed.arrow[..cut]
            .iter()
            .map(|&(start, len, _)| (start as u64, len))
            .collect(),
    }
}

/// The framing alone, before any payload is looked into.
struct Framing {
    /// Bytes from the start whose messages fit in the file.
    sound_len: usize,
    /// Each Arrow message: payload start, payload length, and the sound
    /// length before it (where the file stops framing soundly if this
    /// payload is bad).
    arrow: Vec<(usize, u64, usize)>,
}

/// Walks the message frames of `bytes` as rerun's stream decoder will,
/// stopping at the first one that is cut short or claims more than the file
/// holds.
fn walk_frames(bytes: &[u8]) -> Framing {
    let n = bytes.len();
    let mut framed = Framing {
        sound_len: 0,
        arrow: Vec::new(),
    };
    let mut pos = 0usize;
    'streams: while pos < n {
        if n - pos < STREAM_HEADER || &bytes[pos..pos + 4] != b"RRF2" {
            break;
        }
        pos += STREAM_HEADER;
        framed.sound_len = pos;
        while n - pos >= MESSAGE_HEADER {
            let (kind, len) = (le_u64(bytes, pos), le_u64(bytes, pos + 8));
            if kind > KIND_LAST {
                // The decoder reads a stream header here.
                continue 'streams;
            }
            let start = pos + MESSAGE_HEADER;
            if len > (n - start) as u64 {
                return framed;
            }
            let end = start + len as usize;
            if kind == KIND_ARROW {
                framed.arrow.push((start, len, framed.sound_len));
            }
            pos = end;
            if kind == KIND_END {
                // The stream footer follows the end message.
                if n - pos < STREAM_FOOTER {
                    return framed;
                }
                pos += STREAM_FOOTER;
                framed.sound_len = pos;
                continue 'streams;
            }
            framed.sound_len = pos;
        }
        break;
    }
    framed
}

/// Whether an Arrow message can be given to rerun's decoder: its claimed
/// decompressed size is one its payload can decompress to, and the Arrow
/// IPC stream inside fits (see [`ipc_is_sound`]). A message that does not
/// decode is left to rerun's decoder, which reports it without allocating.
fn arrow_payload_is_sound(message: bytes::Bytes) -> bool {
    let Ok(msg) = re_protos::log_msg::v1alpha1::ArrowMsg::decode(message) else {
        return true;
    };
    dataframe_is_sound(&msg.payload, msg.compression, msg.uncompressed_size)
}

/// Whether an Arrow IPC stream stored with `compression` (the protobuf
/// enum: LZ4 or not) and the claimed `uncompressed_size` can be given to
/// rerun's decoder, which sizes its LZ4 buffer to the claim.
fn dataframe_is_sound(payload: &[u8], compression: i32, uncompressed_size: u64) -> bool {
    use re_protos::common::v1alpha1::Compression;
    if compression != Compression::Lz4 as i32 {
        return ipc_is_sound(payload);
    }
    if uncompressed_size > (payload.len() as u64 + 64) * LZ4_MAX_RATIO {
        return false;
    }
    let mut out = vec![0u8; uncompressed_size as usize];
    match lz4_flex::block::decompress_into(payload, &mut out) {
        Ok(n) => ipc_is_sound(&out[..n]),
        // rerun's decoder fails on it the same way, without allocating more.
        Err(_) => true,
    }
}

/// Whether the messages of an Arrow IPC stream fit in `data`, walked as
/// arrow's stream reader walks them: an optional continuation marker, the
/// metadata length, the metadata (a flatbuffer `Message`), its body. The
/// reader allocates the metadata length and then the body length it finds
/// there before reading either, so a damaged length must not reach it. A
/// stream that ends or does not parse is left to the reader, which reports
/// it.
fn ipc_is_sound(data: &[u8]) -> bool {
    const CONTINUATION: [u8; 4] = [0xff; 4];
    let word = |at: usize| [data[at], data[at + 1], data[at + 2], data[at + 3]];
    let mut pos = 0usize;
    loop {
        if data.len() - pos < 4 {
            return true;
        }
        let mut len = word(pos);
        pos += 4;
        if len == CONTINUATION {
            if data.len() - pos < 4 {
                return true;
            }
            len = word(pos);
            pos += 4;
        }
        let Ok(meta_len) = usize::try_from(i32::from_le_bytes(len)) else {
            return true;
        };
        if meta_len == 0 {
            return true;
        }
        if meta_len > data.len() - pos {
            return false;
        }
        let Ok(message) = rerun::external::arrow::ipc::root_as_message(&data[pos..pos + meta_len])
        else {
            return true;
        };
        pos += meta_len;
        let body = match usize::try_from(message.bodyLength()) {
            Ok(body) if body <= data.len() - pos => body,
            _ => return false,
        };
        // Every buffer of a record or dictionary batch lies in the body
        // (arrow slices the body with them, and panics outside it).
        let batch = message
            .header_as_record_batch()
            .or_else(|| message.header_as_dictionary_batch().and_then(|d| d.data()));
        let inside = |b: &rerun::external::arrow::ipc::Buffer| {
            u64::try_from(b.offset())
                .ok()
                .zip(u64::try_from(b.length()).ok())
                .and_then(|(o, l)| o.checked_add(l))
                .is_some_and(|end| end <= body as u64)
        };
        if let Some(buffers) = batch.and_then(|b| b.buffers()) {
            if !buffers.iter().all(inside) {
                return false;
            }
        }
        pos += body;
    }
}

/// Whether every manifest in the footer message `footer` can be given to
/// rerun's manifest reader: its schema and its data, both Arrow IPC.
fn footer_manifests_are_sound(footer: &[u8]) -> bool {
    let Ok(footer) = re_protos::log_msg::v1alpha1::RrdFooter::decode(footer) else {
        return true;
    };
    footer.manifests.iter().all(|m| {
        let schema = m
            .sorbet_schema
            .as_ref()
            .and_then(|s| s.arrow_schema.as_ref())
            .is_none_or(|b| ipc_is_sound(b));
        let data = m.data.as_ref().is_none_or(|d| {
            d.payload
                .as_ref()
                .is_none_or(|p| dataframe_is_sound(p, d.compression, d.uncompressed_size))
        });
        schema && data
    })
}

/// The chunk manifest of the recording (not the blueprint) in a finished
/// file's footer.
pub(crate) fn recording_manifest(bytes: &[u8]) -> Option<RrdManifest> {
    let footer = footer_span(bytes)?;
    if !footer_manifests_are_sound(&bytes[footer]) {
        return None;
    }
    RawRrdManifest::from_rrd_bytes(bytes)
        .ok()?
        .into_iter()
        .find(|m| m.store_id.kind() == StoreKind::Recording)
        .and_then(|raw| RrdManifest::try_new(&raw).ok())
}

/// Row `i` of a `Tensor:data` list: its two dimensions and its buffer's
/// values (the union's child in use); `None` for any other layout.
fn tensor_parts(
    list: &ListArray,
    i: usize,
) -> Option<((usize, usize), rerun::external::arrow::array::ArrayRef)> {
    if i >= list.len() || list.is_null(i) {
        return None;
    }
    let v = list.value(i);
    let st = v.as_struct_opt()?;
    if st.is_empty() {
        return None;
    }
    let dims = st.column(0).as_list_opt::<i32>()?.value(0);
    let d = dims.as_primitive_opt::<UInt64Type>()?;
    if d.len() != 2 {
        return None;
    }
    let u = st
        .column(st.num_columns() - 1)
        .as_any()
        .downcast_ref::<rerun::external::arrow::array::UnionArray>()?;
    let values = u
        .child(u.type_id(0))
        .as_list_opt::<i32>()?
        .value(u.value_offset(0));
    Some(((d.value(0) as usize, d.value(1) as usize), values))
}

/// Row `i` of a `Tensor:data` list: its (lines, slices) shape and values,
/// from its F16 (or F32) buffer.
pub(crate) fn tensor_at(list: &ListArray, i: usize) -> Option<((usize, usize), Vec<f32>)> {
    let (shape, values) = tensor_parts(list, i)?;
    let out = if let Some(h) = values.as_any().downcast_ref::<Float16Array>() {
        let mut f = vec![0.0f32; h.len()];
        h.values().convert_to_f32_slice(&mut f);
        f
    } else {
        values
            .as_any()
            .downcast_ref::<Float32Array>()?
            .values()
            .to_vec()
    };
    Some((shape, out))
}

/// Row `i` of a `Tensor:data` list of 64-bit floats (the order analysis's
/// arrays): its two dimensions and values; `None` for any other layout or
/// a buffer whose length is not their product.
pub(crate) fn tensor_f64_at(list: &ListArray, i: usize) -> Option<((usize, usize), Vec<f64>)> {
    let (shape, values) = tensor_parts(list, i)?;
    let out = values
        .as_any()
        .downcast_ref::<rerun::external::arrow::array::Float64Array>()?
        .values()
        .to_vec();
    (shape.0.checked_mul(shape.1) == Some(out.len())).then_some((shape, out))
}
