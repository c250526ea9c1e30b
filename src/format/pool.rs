//! A few threads for a writer's costly step (encoding a message,
//! compressing a chunk), with the results kept in file order: each job
//! handed in gives back a ticket, and the writer, holding its tickets in
//! the order the jobs came, takes each result through its own ticket as the
//! threads finish them in any order.

use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;

/// Where one job's result comes back.
pub(crate) type Ticket<O> = Receiver<O>;

/// A job and where its result goes.
type Job<I, O> = (I, SyncSender<O>);

/// Threads turning inputs `I` into outputs `O`.
pub(crate) struct Pool<I, O> {
    jobs: Option<SyncSender<Job<I, O>>>,
    threads: Vec<JoinHandle<()>>,
}

impl<I: Send + 'static, O: Send + 'static> Pool<I, O> {
    /// Starts `threads` threads (at least one) named `name`, each with
    /// state made by `state` on the thread itself (a compressor's
    /// context), running `work`; at most `queued` jobs wait for a thread.
    pub(crate) fn start<S, F>(
        name: &str,
        threads: usize,
        queued: usize,
        state: impl Fn() -> S + Send + Clone + 'static,
        work: F,
    ) -> std::io::Result<Pool<I, O>>
    where
        F: Fn(&mut S, I) -> O + Send + Sync + 'static,
    {
        let (jobs, queue) = sync_channel::<Job<I, O>>(queued);
        let queue = Arc::new(Mutex::new(queue));
        let work = Arc::new(work);
        let mut pool = Pool {
            jobs: Some(jobs),
            threads: Vec::with_capacity(threads.max(1)),
        };
        for _ in 0..threads.max(1) {
            let (queue, work, state) = (Arc::clone(&queue), Arc::clone(&work), state.clone());
            let thread = std::thread::Builder::new()
                .name(name.into())
                .spawn(move || {
                    let mut s = state();
                    loop {
                        // One thread at a time waits for the next job.
                        let job = match queue.lock() {
                            Ok(q) => q.recv(),
                            Err(_) => return,
                        };
                        let Ok((input, reply)) = job else { return };
                        let _ = reply.send(work(&mut s, input));
                    }
                })?;
            pool.threads.push(thread);
        }
        Ok(pool)
    }

    /// Queues `input` (waiting while the queue is full); returns the ticket
    /// its result comes through, or `None` once the threads are gone.
    pub(crate) fn submit(&self, input: I) -> Option<Ticket<O>> {
        let (reply, ticket) = sync_channel(1);
        self.jobs.as_ref()?.send((input, reply)).ok()?;
        Some(ticket)
    }
}

impl<I, O> Drop for Pool<I, O> {
    /// Closes the queue and waits for the threads to finish what they hold.
    fn drop(&mut self) {
        self.jobs = None;
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn results_come_back_in_the_order_the_jobs_went_in() {
        // Earlier jobs take longer, so the threads finish them out of order.
        let pool = Pool::start(
            "test-pool",
            3,
            4,
            || 0u32,
            |done: &mut u32, n: u64| {
                std::thread::sleep(std::time::Duration::from_millis(20 - n % 20));
                *done += 1;
                n * n
            },
        )
        .expect("threads start");
        let (tickets_tx, tickets) = sync_channel::<Ticket<u64>>(8);
        let taker = std::thread::spawn(move || {
            tickets
                .iter()
                .map(|t| t.recv().expect("a result"))
                .collect::<Vec<u64>>()
        });
        for n in 0..40 {
            let ticket = pool.submit(n).expect("queued");
            tickets_tx.send(ticket).expect("taker alive");
        }
        drop(tickets_tx);
        let results = taker.join().expect("taker ends");
        assert_eq!(results, (0..40).map(|n| n * n).collect::<Vec<u64>>());
    }
}
