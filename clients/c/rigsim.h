/* librigsim: a running rig-sim daemon's iceoryx2 services from C (and C++, MATLAB's
 * loadlibrary, LabVIEW's Call Library Function Node, Python's ctypes).
 *
 * Build: `cargo build --release -p librigsim` gives target/release/librigsim.so (shared)
 * and librigsim.a (static; link with -lpthread -ldl -lm). The payload structs are those of
 * rig_sim.h, checked against `rig-sim ipc layout`.
 *
 * Every function returns RIGSIM_OK (0), RIGSIM_NONE (1: nothing waiting) or a negative
 * error; rigsim_last_error() gives the text of the last error on the calling thread ("" after
 * a call that succeeded: each success clears it; valid until the next call on that thread).
 *
 * Handles: a RigSimHandle pointer is a token into the library's table, never dereferenced. A
 * call on a closed handle, a second rigsim_close and a value rigsim_open never returned get
 * RIGSIM_E_CLOSED, never a crash. Threads: any thread may call on any handle; calls on one
 * handle take turns on that handle's lock (one that waits, such as rigsim_latest with a
 * timeout, holds it while it waits), calls on different handles run at once.
 *
 * No function blocks longer than the timeout it takes (or, on one handle, than the call
 * before it); rigsim_close waits up to 0.2 s after the last command (so the daemon reads it).
 * A text cut to a buffer is cut at a character boundary (valid UTF-8). Output pointers are
 * refused when NULL (RIGSIM_E_ARGUMENT), except where a function says NULL is allowed.
 *
 * Subscribers: each open handle holds one subscriber of the daemon's state service (and of
 * its stats and rx services once read). The daemon allows iceoryx2.max-subscribers of each
 * (config, default 16, counting rig-probe, the monitor and the Python kit's readers); one
 * more fails with RIGSIM_E_IPC naming ExceedsMaxSupportedSubscribers.
 */
#ifndef RIGSIM_H
#define RIGSIM_H

#include <stddef.h>
#include <stdint.h>

#include "rig_sim.h"

#ifdef __cplusplus
extern "C" {
#endif

#define RIGSIM_OK 0
#define RIGSIM_NONE 1          /* nothing waiting (not an error) */
#define RIGSIM_E_ARGUMENT (-1) /* a NULL pointer, a bad name, a number out of range */
#define RIGSIM_E_NO_DAEMON (-2) /* no daemon of that instance (within the timeout) */
#define RIGSIM_E_TIMEOUT (-3)  /* no sample, statistics or answer within the timeout */
#define RIGSIM_E_IPC (-4)      /* iceoryx2 refused (e.g. another payload layout) */
#define RIGSIM_E_CLOSED (-5)
#define RIGSIM_E_INTERNAL (-6)

typedef struct RigSimHandle RigSimHandle;

/* Opens INSTANCE (`rig-sim run --instance`), waiting up to TIMEOUT_S for its daemon; the
 * state subscription starts now (earlier samples are not seen). *OUT is NULL on failure. */
int rigsim_open(const char *instance, double timeout_s, RigSimHandle **out);

/* The next sample, or RIGSIM_NONE when none is waiting. */
int rigsim_receive(RigSimHandle *h, RigSimStateSample *out);

/* Every sample waiting, at most CAPACITY, into OUT; *N is how many (RIGSIM_NONE: 0), also
 * when an error stops the batch (the samples before it are valid). */
int rigsim_receive_batch(RigSimHandle *h, RigSimStateSample *out, size_t capacity, size_t *n);

/* The newest sample (reading everything waiting), waiting up to TIMEOUT_S for one. */
int rigsim_latest(RigSimHandle *h, RigSimStateSample *out, double timeout_s);

/* The daemon's newest statistics (one message a second), waiting up to TIMEOUT_S. */
int rigsim_stats(RigSimHandle *h, RigSimStatsMessage *out, double timeout_s);

/* The daemon's newest device-timing message (rig-sim/INSTANCE/rx, sent with the statistics
 * when the mapping supervises a received message or declares a reaction), waiting up to
 * TIMEOUT_S; RIGSIM_E_NO_DAEMON when the daemon publishes none. */
int rigsim_rx_stats(RigSimHandle *h, RigSimRxStatsMessage *out, double timeout_s);

/* One command message (RIG_SIM_CMD_*, A and B as rig_sim.h says); the loop applies it at its
 * next tick or rejects and counts it. To learn whether it was applied, use rigsim_ctl's
 * "set ..." words instead. */
int rigsim_command(RigSimHandle *h, uint32_t kind, double a, double b);

/* The words `rig-sim ctl` takes ("status", "set speed 2.5"); *STATUS is
 * RIG_SIM_CONTROL_DONE (0), _REFUSED (1: understood, and the rig refused it, e.g. a kick
 * beyond an end stop) or _BAD_REQUEST (2: not understood, including a value outside its
 * range such as "set speed 99") and TEXT the answer (NUL-terminated, cut to TEXT_CAPACITY
 * bytes; RIG_SIM_CONTROL_RESPONSE_BYTES + 1 holds any; TEXT may be NULL with capacity 0). */
int rigsim_ctl(RigSimHandle *h, const char *words, double timeout_s, uint32_t *status,
               char *text, size_t text_capacity);

/* Samples received through H and sequence numbers skipped (lost), as rig-probe counts.
 * RECEIVED and GAPS may each be NULL (that count is not written). */
int rigsim_counts(RigSimHandle *h, uint64_t *received, uint64_t *gaps);

/* Takes H out of the table (every later call on it gets RIGSIM_E_CLOSED), waits for a call
 * still running on it in another thread and until the last command had time to be read,
 * releases everything. RIGSIM_OK, or RIGSIM_E_CLOSED for a handle closed already or never
 * opened. NULL is ignored (RIGSIM_OK). */
int rigsim_close(RigSimHandle *h);

const char *rigsim_last_error(void);
const char *rigsim_status_name(int code);
uint32_t rigsim_layout_version(void);

#ifdef __cplusplus
}
#endif

#endif /* RIGSIM_H */
