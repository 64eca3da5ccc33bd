//! A helper thread the real-time loop feeds through lock-free queues: the loop wakes it
//! (unpark: no lock, no allocation), and dropping the handle stops it, wakes it once more so
//! it drains its queue, and joins it. The CAN I/O thread and the iceoryx2 publisher thread
//! are both run this way.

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
        let join = thread::Builder::new()
            .name(name.into())
            .spawn(move || body(flag))?;
        Ok(Self {
            thread: join.thread().clone(),
            stop,
            join: Some(join),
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

    /// Joins a thread that ended on its own (for example while starting up).
    pub fn join(mut self) {
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.stop.store(true, Relaxed);
        self.thread.unpark();
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}
