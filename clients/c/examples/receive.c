/* A DAQ loop in C against a running daemon, through librigsim:
 *   receive INSTANCE COUNT SPEED
 * reads COUNT samples in batches (counting gaps), asks the control service for the daemon's
 * status, sets the roller speed with a command message and waits for a sample whose
 * setpoint shows it, then reads one statistics message. Prints what it saw, one `key value`
 * per line; exits 0 when every step worked, 1 otherwise (the library's message on stderr).
 *
 *   cc -std=c11 -Wall -Iclients/c clients/c/examples/receive.c -Ltarget/release -lrigsim \
 *      -Wl,-rpath,$PWD/target/release -o receive
 */
#include <stdio.h>
#include <stdlib.h>

#include "rigsim.h"

static int check(int status, const char *what) {
    if (status < 0) {
        fprintf(stderr, "%s: %s: %s\n", what, rigsim_status_name(status), rigsim_last_error());
        exit(1);
    }
    return status;
}

int main(int argc, char **argv) {
    if (argc != 4) {
        fprintf(stderr, "usage: receive INSTANCE COUNT SPEED\n");
        return 2;
    }
    size_t count = (size_t)strtoull(argv[2], NULL, 10);
    double speed = strtod(argv[3], NULL);
    RigSimHandle *rig = NULL;
    check(rigsim_open(argv[1], 30.0, &rig), "open");
    printf("layout_version %u\n", rigsim_layout_version());

    RigSimStateSample batch[256];
    uint64_t first = 0, last = 0;
    size_t taken = 0;
    while (taken < count) {
        size_t n = 0;
        size_t want = count - taken < 256 ? count - taken : 256;
        if (check(rigsim_receive_batch(rig, batch, want, &n), "receive_batch") == RIGSIM_NONE) {
            continue; /* the daemon publishes one per tick: poll again */
        }
        if (taken == 0) first = batch[0].sequence;
        last = batch[n - 1].sequence;
        taken += n;
    }
    uint64_t received = 0, gaps = 0;
    check(rigsim_counts(rig, &received, &gaps), "counts");
    printf("received %llu\ngaps %llu\nfirst %llu\nlast %llu\n", (unsigned long long)received,
           (unsigned long long)gaps, (unsigned long long)first, (unsigned long long)last);

    uint32_t status = 99;
    char text[RIG_SIM_CONTROL_RESPONSE_BYTES + 1];
    check(rigsim_ctl(rig, "status", 5.0, &status, text, sizeof text), "ctl");
    printf("ctl_status %u\n", status);

    check(rigsim_command(rig, RIG_SIM_CMD_SET_SPEED, speed, 0.0), "command");
    RigSimStateSample s;
    int seen = 0;
    /* Each rigsim_latest takes at least one new sample (waiting for it): 20 000 samples. */
    for (int i = 0; i < 20000 && !seen; i++) {
        check(rigsim_latest(rig, &s, 5.0), "latest");
        seen = s.roller_setpoint_m_s == speed;
    }
    printf("setpoint_seen %d\n", seen);
    if (seen) printf("setpoint_sequence %llu\n", (unsigned long long)s.sequence);

    /* Statistics come once a second: wait for one of a tick after the command's. */
    RigSimStatsMessage stats;
    do {
        check(rigsim_stats(rig, &stats, 5.0), "stats");
    } while (seen && stats.ticks < s.sequence);
    printf("stats_commands_applied %llu\n", (unsigned long long)stats.commands_applied);

    /* Not understood is an answer, not an error: a speed above the rig's top is outside the
     * words' range (RIG_SIM_CONTROL_BAD_REQUEST, 2). */
    check(rigsim_ctl(rig, "set speed 99", 5.0, &status, text, sizeof text), "ctl");
    printf("rejected_status %u\n", status);
    rigsim_close(rig);
    return seen ? 0 : 1;
}
