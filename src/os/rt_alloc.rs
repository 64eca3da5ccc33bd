//! A real-time allocator for one thread: the loop thread's allocations come from a TLSF pool
//! (O(1) allocate and free, the `rlsf` crate) that was allocated, pre-faulted and locked before
//! the loop started; every other thread keeps the system allocator.
//!
//! Why: iceoryx2 0.10 allocates a small reference-counted state for every sample it loans
//! (`Publisher::loan_uninit`, and `send_copy` through it) and frees it when the sample is
//! sent. Served from this pool, publishing from the real-time thread makes no call into the
//! system allocator, takes no lock and makes no system call; the pool's occupancy after a tick
//! equals its occupancy before (tests/no_alloc.rs checks both over every path of the loop).
//!
//! How it routes: [`RtAllocator`] is the process's global allocator (the binaries declare it;
//! `F` is the fallback, the system allocator). A thread-local flag, set by [`enter`] on the one
//! thread that owns the pool, sends that thread's allocations to the pool; when the pool is
//! full, or for any other thread, they go to `F` and the owner's are counted as
//! [`PoolStats::fallbacks`]. A pool block freed by another thread (a value that outlived the
//! tick and crossed threads) is not touched there: it is pushed onto a lock-free list that the
//! owner drains at its next allocation, so the TLSF structure only ever sees its owner.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::{Cell, UnsafeCell};
use std::mem::MaybeUninit;
use std::ptr::{self, NonNull};
use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};

/// TLSF bitmaps: 28 first-level classes reach blocks of 32 B << 28 (8 GiB) well beyond any
/// pool; 16 second-level classes per first level bound the internal fragmentation to 1/16.
type Pool = rlsf::Tlsf<'static, u32, u16, 28, 16>;

/// The smallest payload handed out: room for a block freed by another thread to carry its
/// list link and alignment while it waits for the owner.
const MIN_BLOCK_BYTES: usize = std::mem::size_of::<ForeignFree>();
const PAGE_BYTES: usize = 4096;

/// A pool block freed on another thread, waiting in the block's own memory.
#[repr(C)]
struct ForeignFree {
    next: *mut ForeignFree,
    align: usize,
    size: usize,
}

struct Shared {
    pool: UnsafeCell<Pool>,
    /// The pool's memory: `[start, end)`; 0 = no pool yet.
    start: AtomicUsize,
    end: AtomicUsize,
    /// One owner at a time (set by [`enter`], cleared when its guard drops).
    owned: AtomicBool,
    in_use_bytes: AtomicUsize,
    allocations: AtomicU64,
    fallbacks: AtomicU64,
    foreign_frees: AtomicU64,
    foreign: AtomicPtr<ForeignFree>,
}

// SAFETY: `pool` is only touched by the thread that holds the ownership flag (`owned`, set by
// `enter` with a compare-exchange); everything else is atomic.
unsafe impl Sync for Shared {}

static SHARED: Shared = Shared {
    pool: UnsafeCell::new(Pool::new()),
    start: AtomicUsize::new(0),
    end: AtomicUsize::new(0),
    owned: AtomicBool::new(false),
    in_use_bytes: AtomicUsize::new(0),
    allocations: AtomicU64::new(0),
    fallbacks: AtomicU64::new(0),
    foreign_frees: AtomicU64::new(0),
    foreign: AtomicPtr::new(ptr::null_mut()),
};

thread_local! {
    // const-initialised: reading it never allocates.
    static ON_POOL: Cell<bool> = const { Cell::new(false) };
}

fn on_pool() -> bool {
    ON_POOL.try_with(Cell::get).unwrap_or(false)
}

fn in_pool(p: *mut u8) -> bool {
    // `end` first: its Release store in `set_up` publishes `start`.
    let end = SHARED.end.load(Ordering::Acquire);
    if end == 0 {
        return false;
    }
    let a = p as usize;
    a >= SHARED.start.load(Ordering::Relaxed) && a < end
}

/// The pool's payload layout of a request: at least [`MIN_BLOCK_BYTES`].
fn pool_layout(layout: Layout) -> Layout {
    Layout::from_size_align(layout.size().max(MIN_BLOCK_BYTES), layout.align()).unwrap_or(layout)
}

/// The process's allocator: the owner thread's requests go to the pool, all others to `F`.
pub struct RtAllocator<F: GlobalAlloc = System> {
    fallback: F,
}

impl<F: GlobalAlloc> RtAllocator<F> {
    pub const fn new(fallback: F) -> Self {
        Self { fallback }
    }
}

impl RtAllocator<System> {
    pub const fn system() -> Self {
        Self::new(System)
    }
}

/// Frees the blocks other threads handed back. Owner only.
///
/// # Safety
/// The caller owns the pool (its thread's `ON_POOL` is set).
unsafe fn drain_foreign(pool: &mut Pool) {
    // Nearly always empty: a plain load, no read-modify-write, on every allocation.
    if SHARED.foreign.load(Ordering::Relaxed).is_null() {
        return;
    }
    let mut p = SHARED.foreign.swap(ptr::null_mut(), Ordering::Acquire);
    while !p.is_null() {
        // SAFETY: every entry is a pool block another thread wrote a ForeignFree into.
        let (next, align, size) = unsafe { ((*p).next, (*p).align, (*p).size) };
        // SAFETY: the block came from this pool with this alignment.
        unsafe { pool.deallocate(NonNull::new_unchecked(p.cast()), align) };
        SHARED.in_use_bytes.fetch_sub(size, Ordering::Relaxed);
        p = next;
    }
}

unsafe impl<F: GlobalAlloc> GlobalAlloc for RtAllocator<F> {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if on_pool() {
            // SAFETY: only the owner thread gets here (ON_POOL is set by `enter` alone).
            let pool = unsafe { &mut *SHARED.pool.get() };
            unsafe { drain_foreign(pool) };
            let l = pool_layout(layout);
            if let Some(p) = pool.allocate(l) {
                SHARED.in_use_bytes.fetch_add(l.size(), Ordering::Relaxed);
                SHARED.allocations.fetch_add(1, Ordering::Relaxed);
                return p.as_ptr();
            }
            SHARED.fallbacks.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: forwarded as the caller gave it.
        unsafe { self.fallback.alloc(layout) }
    }

    unsafe fn dealloc(&self, p: *mut u8, layout: Layout) {
        if !in_pool(p) {
            // SAFETY: not a pool block, so the fallback gave it out.
            return unsafe { self.fallback.dealloc(p, layout) };
        }
        let l = pool_layout(layout);
        if on_pool() {
            // SAFETY: the owner thread, a block of this pool with this alignment.
            let pool = unsafe { &mut *SHARED.pool.get() };
            unsafe { pool.deallocate(NonNull::new_unchecked(p), l.align()) };
            SHARED.in_use_bytes.fetch_sub(l.size(), Ordering::Relaxed);
            return;
        }
        // Another thread: leave the block for the owner (lock-free push).
        let entry = p.cast::<ForeignFree>();
        // SAFETY: the block is ours now, at least MIN_BLOCK_BYTES long and aligned for
        // usize (every pool payload is).
        unsafe {
            entry.write(ForeignFree {
                next: ptr::null_mut(),
                align: l.align(),
                size: l.size(),
            })
        };
        let mut head = SHARED.foreign.load(Ordering::Relaxed);
        loop {
            // SAFETY: as above.
            unsafe { (*entry).next = head };
            match SHARED.foreign.compare_exchange_weak(
                head,
                entry,
                Ordering::Release,
                Ordering::Relaxed,
            ) {
                Ok(_) => break,
                Err(now) => head = now,
            }
        }
        SHARED.foreign_frees.fetch_add(1, Ordering::Relaxed);
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PoolError {
    #[error("the real-time pool is already set up")]
    AlreadySetUp,
    #[error("cannot allocate a real-time pool of {0} bytes")]
    NoMemory(usize),
    #[error("another thread already allocates from the real-time pool")]
    AlreadyOwned,
    #[error("no real-time pool: call rt_alloc::set_up first")]
    NoPool,
    #[error("a real-time pool of {0} bytes is not a size: give at least one page")]
    BadSize(usize),
}

/// Set once, by the first `set_up` (so two calls can never both insert memory).
static SETTING_UP: AtomicBool = AtomicBool::new(false);

/// Allocates the pool (`bytes`, rounded up to pages) from the system, writes every page so
/// that none faults later, and locks it in memory (a refusal of mlock is returned as a
/// warning, as the rest of the real-time set-up does). Once per process; the pool is never
/// given back.
pub fn set_up(bytes: usize) -> Result<Option<String>, PoolError> {
    let rounded = bytes
        .checked_next_multiple_of(PAGE_BYTES)
        .filter(|&b| b > 0)
        .ok_or(PoolError::BadSize(bytes))?;
    let layout =
        Layout::from_size_align(rounded, PAGE_BYTES).map_err(|_| PoolError::BadSize(bytes))?;
    if SETTING_UP
        .compare_exchange(false, true, Ordering::AcqRel, Ordering::Acquire)
        .is_err()
    {
        return Err(PoolError::AlreadySetUp);
    }
    let bytes = rounded;
    // SAFETY: a non-zero layout; the memory lives for the rest of the process.
    let base = unsafe { System.alloc(layout) };
    if base.is_null() {
        SETTING_UP.store(false, Ordering::Release);
        return Err(PoolError::NoMemory(bytes));
    }
    // Pre-fault: touch every page now, not in the loop.
    // SAFETY: `base` points to `bytes` writable bytes.
    unsafe { ptr::write_bytes(base, 0, bytes) };
    // SAFETY: the range was just allocated.
    let warning = (unsafe { libc::mlock(base.cast(), bytes) } != 0).then(|| {
        format!(
            "mlock of the {bytes}-byte real-time pool refused ({}): raise RLIMIT_MEMLOCK \
             (LimitMEMLOCK= in the unit, ulimit -l)",
            std::io::Error::last_os_error()
        )
    });
    // SAFETY: `bytes` fresh bytes, never freed; no thread can allocate from the pool before
    // `end` is published below, and `enter` requires it.
    let block = unsafe { std::slice::from_raw_parts_mut(base.cast::<MaybeUninit<u8>>(), bytes) };
    // SAFETY: the pool is not owned yet (no `enter` succeeds while `end` is 0).
    unsafe { (*SHARED.pool.get()).insert_free_block(block) };
    SHARED.start.store(base as usize, Ordering::Release);
    SHARED.end.store(base as usize + bytes, Ordering::Release);
    Ok(warning)
}

/// While it lives, this thread allocates from the pool.
pub struct PoolGuard {
    // Not Send: the flag belongs to the thread that set it.
    _thread: std::marker::PhantomData<*const ()>,
}

impl Drop for PoolGuard {
    fn drop(&mut self) {
        let _ = ON_POOL.try_with(|f| f.set(false));
        SHARED.owned.store(false, Ordering::Release);
    }
}

/// Makes this thread the pool's owner until the guard drops.
pub fn enter() -> Result<PoolGuard, PoolError> {
    if SHARED.end.load(Ordering::Acquire) == 0 {
        return Err(PoolError::NoPool);
    }
    SHARED
        .owned
        .compare_exchange(false, true, Ordering::Acquire, Ordering::Relaxed)
        .map_err(|_| PoolError::AlreadyOwned)?;
    ON_POOL.with(|f| f.set(true));
    Ok(PoolGuard {
        _thread: std::marker::PhantomData,
    })
}

/// Whether [`set_up`] has run.
pub fn is_set_up() -> bool {
    SHARED.end.load(Ordering::Acquire) != 0
}

/// What the pool has done so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct PoolStats {
    pub size_bytes: usize,
    /// Payload bytes handed out and not yet freed (blocks freed by another thread count
    /// until the owner takes them back).
    pub in_use_bytes: usize,
    pub allocations: u64,
    /// The owner's allocations the pool could not serve (full): they went to the system
    /// allocator.
    pub fallbacks: u64,
    /// Pool blocks freed by another thread (handed back to the owner).
    pub foreign_frees: u64,
}

pub fn stats() -> PoolStats {
    let end = SHARED.end.load(Ordering::Acquire);
    PoolStats {
        size_bytes: end.saturating_sub(SHARED.start.load(Ordering::Relaxed)),
        in_use_bytes: SHARED.in_use_bytes.load(Ordering::Relaxed),
        allocations: SHARED.allocations.load(Ordering::Relaxed),
        fallbacks: SHARED.fallbacks.load(Ordering::Relaxed),
        foreign_frees: SHARED.foreign_frees.load(Ordering::Relaxed),
    }
}
