//! The thread a recorder writes its file on. The run copies each instant
//! into a block, hands the full block over and carries on with an emptied
//! one the thread gave back; at the end it hands over what closes the file
//! (the event log, the summary) and, once every recorder has been told,
//! waits for the file to be written. A write error stops the thread, and the
//! next hand-over returns it.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

use super::RecordError;

/// Blocks in flight between the run and the thread: one being written, one
/// queued, while the run fills the next.
const BLOCKS_IN_FLIGHT: usize = 2;

/// A block of instants the run fills and the thread writes.
pub(crate) trait Block: Default + Send + 'static {
    /// Whether it holds no instant.
    fn is_empty(&self) -> bool;
    /// Empties it, keeping its allocations, for the run to refill.
    fn clear(&mut self);
}

/// What a recorder's thread does with what it is handed.
pub(crate) trait BlockWriter: Send + 'static {
    /// The instants the run hands over at a time.
    type Block: Block;
    /// What the run hands over at its end.
    type Last: Send + 'static;
    /// Runs first, on the thread (records that do not depend on the run).
    fn start(&mut self) -> Result<(), RecordError> {
        Ok(())
    }
    /// Writes the instants of `block`.
    fn write_block(&mut self, block: &Self::Block) -> Result<(), RecordError>;
    /// Writes what ends the file and closes it.
    fn finish(self, last: Self::Last) -> Result<(), RecordError>;
}

/// What the thread is told.
enum Job<W: BlockWriter> {
    Block(W::Block),
    Last(W::Last),
}

/// The run's side of a recorder's thread.
pub(crate) struct WriterThread<W: BlockWriter> {
    /// The recording's final path, for messages.
    path: PathBuf,
    /// The file's kind in messages (".rrd", "MCAP").
    format: &'static str,
    jobs: Option<SyncSender<Job<W>>>,
    /// Written blocks coming back emptied.
    spare: Receiver<W::Block>,
    thread: Option<JoinHandle<Result<(), RecordError>>>,
    /// Whether the thread has been handed the end.
    ended: bool,
}

impl<W: BlockWriter> WriterThread<W> {
    /// Starts `writer` on a thread named `name`, writing the recording
    /// whose final path is `path`.
    pub(crate) fn start(
        name: &str,
        format: &'static str,
        path: &Path,
        writer: W,
    ) -> Result<WriterThread<W>, RecordError> {
        let (jobs, inbox) = sync_channel(BLOCKS_IN_FLIGHT);
        let (spare_tx, spare) = sync_channel(BLOCKS_IN_FLIGHT + 1);
        let thread = std::thread::Builder::new()
            .name(name.into())
            .spawn(move || serve(writer, &inbox, &spare_tx))
            .map_err(|e| RecordError::io(path, e))?;
        Ok(WriterThread {
            path: path.to_path_buf(),
            format,
            jobs: Some(jobs),
            spare,
            thread: Some(thread),
            ended: false,
        })
    }

    /// Hands `block` over unless it is empty, leaving an emptied one (a
    /// written block given back, or a new one) in its place.
    pub(crate) fn hand_block(&mut self, block: &mut W::Block) -> Result<(), RecordError> {
        if block.is_empty() {
            return Ok(());
        }
        let mut next = self.spare.try_recv().unwrap_or_default();
        std::mem::swap(&mut next, block);
        self.send(Job::Block(next))
    }

    /// Whether the end has been handed over.
    pub(crate) fn ended(&self) -> bool {
        self.ended
    }

    /// Hands over the end of the run; the thread writes it and closes the
    /// file while the caller goes on (to tell the other recorders).
    pub(crate) fn end(&mut self, last: W::Last) -> Result<(), RecordError> {
        self.ended = true;
        self.send(Job::Last(last))
    }

    /// Waits for the thread: the file is written, or the first error.
    pub(crate) fn join(&mut self) -> Result<(), RecordError> {
        self.jobs = None;
        match self.thread.take().map(JoinHandle::join) {
            Some(Ok(result)) => result,
            Some(Err(_)) => Err(RecordError::io(
                &self.path,
                std::io::Error::other(format!("the {} writer thread panicked", self.format)),
            )),
            None => Ok(()),
        }
    }

    /// Hands `job` over; if the thread has stopped, returns why.
    fn send(&mut self, job: Job<W>) -> Result<(), RecordError> {
        let sent = self.jobs.as_ref().is_some_and(|j| j.send(job).is_ok());
        if sent {
            return Ok(());
        }
        self.join()?;
        Err(RecordError::io(
            &self.path,
            std::io::Error::other(format!("the {} writer stopped", self.format)),
        ))
    }
}

impl<W: BlockWriter> Drop for WriterThread<W> {
    /// Dropped before the end (the run failed): the thread stops before
    /// the file goes.
    fn drop(&mut self) {
        self.jobs = None;
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// The thread: writes blocks until it is handed the end or the run goes.
fn serve<W: BlockWriter>(
    mut writer: W,
    jobs: &Receiver<Job<W>>,
    spare: &SyncSender<W::Block>,
) -> Result<(), RecordError> {
    writer.start()?;
    while let Ok(job) = jobs.recv() {
        match job {
            Job::Block(mut block) => {
                writer.write_block(&block)?;
                block.clear();
                // The run may already have enough blocks: then this one goes.
                let _ = spare.try_send(block);
            }
            Job::Last(last) => return writer.finish(last),
        }
    }
    // The run ended without finishing (it failed): the file is dropped.
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Default)]
    struct Numbers(Vec<u32>);

    impl Block for Numbers {
        fn is_empty(&self) -> bool {
            self.0.is_empty()
        }
        fn clear(&mut self) {
            self.0.clear();
        }
    }

    /// Sums what it is handed; fails on a block holding `fail_on`.
    struct Summer {
        total: u64,
        fail_on: u32,
        out: SyncSender<u64>,
    }

    impl BlockWriter for Summer {
        type Block = Numbers;
        type Last = u64;
        fn write_block(&mut self, block: &Numbers) -> Result<(), RecordError> {
            if block.0.contains(&self.fail_on) {
                return Err(RecordError::io(
                    Path::new("t"),
                    std::io::Error::other("no space left"),
                ));
            }
            self.total += block.0.iter().map(|&n| u64::from(n)).sum::<u64>();
            Ok(())
        }
        fn finish(self, last: u64) -> Result<(), RecordError> {
            let _ = self.out.send(self.total + last);
            Ok(())
        }
    }

    fn writer(fail_on: u32) -> (WriterThread<Summer>, Receiver<u64>) {
        let (out, got) = sync_channel(1);
        let summer = Summer {
            total: 0,
            fail_on,
            out,
        };
        let thread = WriterThread::start("test-writer", "test", Path::new("t"), summer);
        (thread.expect("thread starts"), got)
    }

    #[test]
    fn every_block_is_written_before_the_end_and_blocks_come_back_empty() {
        let (mut w, got) = writer(u32::MAX);
        let mut block = Numbers::default();
        for n in 1..=1000 {
            block.0.push(n);
            if block.0.len() == 7 {
                w.hand_block(&mut block).expect("handed");
                assert!(block.0.is_empty(), "the block handed back is emptied");
            }
        }
        w.hand_block(&mut block).expect("handed");
        assert!(!w.ended());
        w.end(5).expect("ended");
        assert!(w.ended());
        w.join().expect("written");
        assert_eq!(got.recv().ok(), Some(500_500 + 5));
    }

    #[test]
    fn a_write_error_comes_back_at_the_next_hand_over() {
        let (mut w, _) = writer(3);
        let mut block = Numbers(vec![1, 2, 3]);
        w.hand_block(&mut block)
            .expect("the first hand-over is queued");
        // The thread stops at once; a hand-over queued before it did still
        // succeeds, so keep handing for up to two seconds.
        let mut error = None;
        for n in 0..400 {
            block.0.push(n + 10);
            if let Err(e) = w.hand_block(&mut block) {
                error = Some(e.to_string());
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let error = error.expect("a later hand-over fails");
        assert!(error.contains("no space left"), "{error}");
    }
}
