//! `send_columns` for columns whose rows are already in time order, without the sort.
//!
//! `RecordingStream::send_columns` builds its chunk with `Chunk::from_auto_row_ids`, which
//! first computes a stable permutation that orders the rows by their times (a sort whose
//! comparator looks each timeline up in a hash map, on every comparison), then gives the rows
//! the chunk id's successors as row ids, converted through Arrow's builder one id at a time,
//! and reorders the rows only when the permutation is not the identity. The recorder's
//! columns hold one row per tick in tick order, so the permutation is always the identity
//! (callgrind, 200 s of uhi-general in-process: the sort was 16 % of the recorder thread's
//! instructions, the row ids' conversion 10 %).
//!
//! [`send_in_order`] builds the same chunk — the same row ids, the same columns, flagged
//! sorted — with `Chunk::new` once it has checked that every time column is non-decreasing
//! (then the stable sort by the timelines in any order leaves every row where it is), and
//! hands it to `RecordingStream::send_chunk`, where `send_columns` ends too. Columns out of
//! order go through `send_columns` unchanged.

use rerun::external::arrow::array::FixedSizeBinaryArray;
use rerun::external::arrow::buffer::Buffer;
use rerun::log::{Chunk, ChunkComponents, ChunkId};
use rerun::{RecordingStream, RecordingStreamError, SerializedComponentColumn, TimeColumn};

use crate::RecorderError;

/// Sends `columns` at the times of `indexes` as one chunk of `path`: what
/// `rec.send_columns(path, indexes, columns)` sends, built without its sort when the rows are
/// in time order already.
pub fn send_in_order<const N: usize>(
    rec: &RecordingStream,
    path: &str,
    indexes: [TimeColumn; N],
    columns: impl IntoIterator<Item = SerializedComponentColumn>,
) -> Result<(), RecorderError> {
    let in_order = indexes
        .iter()
        .all(|c| c.times_raw().windows(2).all(|w| w[0] <= w[1]));
    if !in_order {
        rec.send_columns(path, indexes, columns)?;
        return Ok(());
    }
    let rows = indexes.first().map_or(0, TimeColumn::num_rows);
    let id = ChunkId::new();
    let timelines = indexes
        .into_iter()
        .map(|c| (*c.timeline().name(), c))
        .collect();
    let components: ChunkComponents = columns
        .into_iter()
        .map(|c| (c.descriptor, c.list_array))
        .collect();
    let chunk = Chunk::new(
        id,
        path.into(),
        Some(true),
        successor_row_ids(id, rows),
        timelines,
        components,
    )
    .map_err(RecordingStreamError::from)?;
    rec.send_chunk(chunk);
    Ok(())
}

/// The row ids `Chunk::from_auto_row_ids` gives a chunk of `rows` rows: the successors of the
/// chunk id (its counter + 1, + 2, …), as Arrow's 16-byte values, most significant byte first
/// (`Tuid::as_bytes`, the layout of `RowId::arrow_from_slice`).
pub fn successor_row_ids(id: ChunkId, rows: usize) -> FixedSizeBinaryArray {
    let mut bytes = Vec::with_capacity(16 * rows);
    for i in 1..=rows as u64 {
        bytes.extend_from_slice(&id.incremented_by(i).as_bytes());
    }
    FixedSizeBinaryArray::new(16, Buffer::from_vec(bytes), None)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rerun::log::RowId;
    use rerun::Timeline;

    /// The row ids are those of `from_auto_row_ids`: the chunk id's successors, through
    /// Rerun's own conversion.
    #[test]
    fn row_ids_are_the_chunk_ids_successors() {
        let id = ChunkId::new();
        let want: Vec<RowId> =
            std::iter::successors(Some(RowId::from_tuid(id.next())), |r| Some(r.next()))
                .take(1000)
                .collect();
        assert_eq!(successor_row_ids(id, 1000), RowId::arrow_from_slice(&want));
        assert_eq!(successor_row_ids(id, 0), RowId::arrow_from_slice(&[]));
    }

    fn columns(ticks: Vec<i64>) -> [TimeColumn; 2] {
        let ns: Vec<i64> = ticks.iter().map(|k| k * 40_000_000).collect();
        [
            TimeColumn::new_sequence("tick", ticks),
            TimeColumn::new(None, Timeline::new_duration("sim_time"), ns.into()),
        ]
    }

    /// A chunk sent in order holds what `send_columns` sends (rows, times, values, row ids
    /// ascending); one out of order is sent by `send_columns`, which sorts it.
    #[test]
    fn chunks_match_send_columns() {
        let sent = |ticks: Vec<i64>, values: Vec<f64>, ours: bool| {
            let (rec, storage) = rerun::RecordingStreamBuilder::new("floe-test")
                .memory()
                .expect("memory recording");
            let cols = rerun::Scalars::new(values)
                .columns_of_unit_batches()
                .expect("columns");
            if ours {
                send_in_order(&rec, "plots/x", columns(ticks), cols).expect("sent");
            } else {
                rec.send_columns("plots/x", columns(ticks), cols)
                    .expect("sent");
            }
            rec.flush_blocking().expect("flushed");
            let chunks: Vec<Chunk> = storage
                .take()
                .into_iter()
                .filter_map(|m| match m {
                    rerun::log::LogMsg::ArrowMsg(_, a) => Chunk::from_arrow_msg(&a).ok(),
                    _ => None,
                })
                .filter(|c| c.entity_path().to_string() == "/plots/x")
                .collect();
            assert_eq!(chunks.len(), 1, "one chunk of /plots/x");
            chunks.into_iter().next().expect("a chunk")
        };
        for ticks in [vec![0, 1, 2, 5, 9], vec![3, 1, 2, 0, 4], vec![7]] {
            let values: Vec<f64> = ticks.iter().map(|&k| 0.5 * k as f64 - 1.0).collect();
            let ours = sent(ticks.clone(), values.clone(), true);
            let theirs = sent(ticks.clone(), values, false);
            assert_eq!(ours.is_row_ids_sorted(), theirs.is_row_ids_sorted());
            assert!(ours.is_row_ids_sorted_uncached(), "{ticks:?}");
            assert_eq!(ours.entity_path(), theirs.entity_path());
            assert_eq!(ours.timelines(), theirs.timelines(), "{ticks:?}");
            assert_eq!(ours.components(), theirs.components(), "{ticks:?}");
            for c in [&ours, &theirs] {
                let want: Vec<_> = (1..=c.num_rows() as u64)
                    .map(|i| c.id().incremented_by(i))
                    .collect();
                let got: Vec<_> = c.row_ids_slice().iter().map(|r| **r).collect();
                assert_eq!(got, want, "{ticks:?}: the chunk id's successors");
            }
        }
    }
}
