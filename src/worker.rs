//! A helper thread the real-time loop feeds through lock-free queues: the loop wakes it
//! (unpark: no lock, no allocation), and dropping the handle stops it, wakes it once more so
//! it drains its queue, and joins it. The CAN I/O thread, the ctl server, the recorder, the
//! statistics and the lockstep publisher are run this way, each off the loop's CPU
//! ([`crate::os::realtime::keep_off_loop_cpu`]).

use crossbeam::queue::ArrayQueue;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering::Relaxed};
use std::thread::{self, JoinHandle};

pub struct Worker {
    thread: thread::Thread,
    stop: Arc<AtomicBool>,
    join: Option<JoinHandle<()>>,
}

impl Worker {
    /// Starts `body` on a thread called `name`; `body` runs until the flag it is given is set.
    pub fn spawn(
        name: &str,
        body: impl FnOnce(Arc<AtomicBool>) + Send + 'static,
    ) -> std::io::Result<Self> {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let join = thread::Builder::new().name(name.into()).spawn(move || {
            crate::os::realtime::keep_off_loop_cpu();
            body(flag)
        })?;
        Ok(Self {
            thread: join.thread().clone(),
            stop,
            join: Some(join),
        })
    }

    /// Starts a thread that sets itself up first: `setup` runs on the new thread (so the
    /// ports it makes belong to it), this call returns once `setup` succeeded or with its
    /// error, and then `body` runs with what `setup` made until the stop flag is set.
    pub fn spawn_after<S>(
        name: &str,
        setup: impl FnOnce() -> anyhow::Result<S> + Send + 'static,
        body: impl FnOnce(S, &AtomicBool) + Send + 'static,
    ) -> anyhow::Result<Self> {
        Self::begin_after(name, setup, body)?.ready()
    }

    /// As [`Self::spawn_after`], without waiting for `setup`: several threads' set-ups then
    /// run side by side, each waited for with [`Starting::ready`].
    pub fn begin_after<S>(
        name: &str,
        setup: impl FnOnce() -> anyhow::Result<S> + Send + 'static,
        body: impl FnOnce(S, &AtomicBool) + Send + 'static,
    ) -> anyhow::Result<Starting> {
        let (ready_tx, ready) = std::sync::mpsc::sync_channel::<Result<(), String>>(1);
        let worker = Self::spawn(name, move |stop| match setup() {
            Ok(made) => {
                let _ = ready_tx.send(Ok(()));
                body(made, &stop);
            }
            Err(e) => {
                let _ = ready_tx.send(Err(format!("{e:#}")));
            }
        })?;
        Ok(Starting {
            worker,
            ready,
            name: name.to_owned(),
        })
    }

    /// No thread at all: `wake` is harmless, dropping does nothing (queues without a consumer).
    pub fn none() -> Self {
        Self {
            thread: thread::current(),
            stop: Arc::new(AtomicBool::new(false)),
            join: None,
        }
    }

    #[inline]
    pub fn wake(&self) {
        self.thread.unpark();
    }

    /// Tells the thread to stop without waiting for it (dropping the handle then joins it):
    /// several told at once end side by side.
    pub fn ask_to_stop(&self) {
        self.stop.store(true, Relaxed);
        self.thread.unpark();
    }

    /// A thread that is still running (not [`Self::none`], not ended).
    pub fn running(&self) -> bool {
        self.join.as_ref().is_some_and(|j| !j.is_finished())
    }

    /// Pushes `item` into `queue`, this thread's input, waking the thread and yielding until
    /// there is room (lockstep: no deadline to keep, nothing may be lost).
    pub fn push_waiting<T>(&self, queue: &ArrayQueue<T>, mut item: T) {
        while let Err(back) = queue.push(item) {
            item = back;
            self.wake();
            thread::yield_now();
        }
    }

    /// Joins a thread that ended on its own (for example while starting up).
    pub fn join(mut self) {
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

/// A thread whose set-up may still be running ([`Worker::begin_after`]). Dropped without
/// [`Self::ready`], it is stopped and joined once its set-up is done.
pub struct Starting {
    worker: Worker,
    ready: std::sync::mpsc::Receiver<Result<(), String>>,
    name: String,
}

impl Starting {
    /// Waits for the set-up: the running thread, or the set-up's error (the thread joined).
    pub fn ready(self) -> anyhow::Result<Worker> {
        let Self {
            worker,
            ready,
            name,
        } = self;
        match ready.recv() {
            Ok(Ok(())) => Ok(worker),
            Ok(Err(e)) => {
                worker.join();
                anyhow::bail!(e)
            }
            Err(_) => anyhow::bail!("the {name} thread ended while starting"),
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.ask_to_stop();
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}
