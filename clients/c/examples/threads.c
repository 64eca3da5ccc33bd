/* One librigsim handle shared by four threads, then misused on purpose: what a LabVIEW or
 * MATLAB host that calls from several threads, or closes twice, meets. Valid C11 and C++11.
 *
 *   cc -std=c11 -Wall -Wextra -Werror -pedantic -I clients/c clients/c/examples/threads.c \
 *      -L target/release -lrigsim -lpthread -o threads
 *   LD_LIBRARY_PATH=target/release ./threads INSTANCE
 *
 * Prints one `name value` line per check (the test reads them) and exits 0 when every call
 * answered as rigsim.h says.
 */
#include <pthread.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "rigsim.h"

#define THREADS 4
#define CALLS 300

static RigSimHandle *shared;
static int failures;
static pthread_mutex_t failures_lock = PTHREAD_MUTEX_INITIALIZER;

static void failed(const char *what, int code) {
    pthread_mutex_lock(&failures_lock);
    failures++;
    fprintf(stderr, "%s: %s (%s)\n", what, rigsim_status_name(code), rigsim_last_error());
    pthread_mutex_unlock(&failures_lock);
}

/* Each thread mixes every kind of call on the one handle. */
static void *worker(void *arg) {
    int id = *(const int *)arg;
    RigSimStateSample s;
    uint64_t received = 0;
    uint32_t status = 0;
    char text[64];
    int k;
    for (k = 0; k < CALLS; k++) {
        int r = rigsim_receive(shared, &s);
        if (r != RIGSIM_OK && r != RIGSIM_NONE) failed("receive", r);
        r = rigsim_counts(shared, &received, NULL);
        if (r != RIGSIM_OK) failed("counts", r);
        if (k % 50 == id) {
            r = rigsim_ctl(shared, "status", 5.0, &status, text, sizeof text);
            if (r != RIGSIM_OK) failed("ctl", r);
        }
    }
    return NULL;
}

int main(int argc, char **argv) {
    const char *instance = argc > 1 ? argv[1] : "default";
    pthread_t threads[THREADS];
    int ids[THREADS];
    RigSimStateSample s;
    uint64_t received = 0, gaps = 0;
    int i, r;

    r = rigsim_open(instance, 10.0, &shared);
    if (r != RIGSIM_OK) {
        fprintf(stderr, "open: %s\n", rigsim_last_error());
        return 2;
    }
    r = rigsim_latest(shared, &s, 5.0);
    printf("latest %d\n", r);
    for (i = 0; i < THREADS; i++) {
        ids[i] = i;
        pthread_create(&threads[i], NULL, worker, &ids[i]);
    }
    for (i = 0; i < THREADS; i++) pthread_join(threads[i], NULL);
    printf("thread_failures %d\n", failures);

    /* A daemon without CAN supervision publishes no device timing: said, not waited for. */
    {
        static RigSimRxStatsMessage rx;
        printf("rx_without_service %d\n", rigsim_rx_stats(shared, &rx, 0.2));
        printf("rx_names_service %d\n", strstr(rigsim_last_error(), "/rx") != NULL);
    }
    /* NULL for a count is allowed; a success clears the last error. */
    rigsim_receive(NULL, &s);
    printf("null_handle %d\n", rigsim_receive(NULL, &s));
    printf("counts_null %d\n", rigsim_counts(shared, NULL, &gaps));
    printf("last_error_after_success %d\n", (int)strlen(rigsim_last_error()));
    printf("receive_null_out %d\n", rigsim_receive(shared, NULL));

    /* Closed: every call, and a second close, answer RIGSIM_E_CLOSED. */
    printf("close %d\n", rigsim_close(shared));
    printf("receive_after_close %d\n", rigsim_receive(shared, &s));
    printf("counts_after_close %d\n", rigsim_counts(shared, &received, &gaps));
    printf("latest_after_close %d\n", rigsim_latest(shared, &s, 0.1));
    printf("command_after_close %d\n", rigsim_command(shared, 1, 1.0, 0.0));
    printf("close_again %d\n", rigsim_close(shared));
    printf("last_error_names_it %d\n", strstr(rigsim_last_error(), "not an open handle") != NULL);

    /* A value rigsim_open never returned. */
    {
        RigSimHandle *foreign = (RigSimHandle *)(uintptr_t)0x12345678u;
        printf("foreign_receive %d\n", rigsim_receive(foreign, &s));
        printf("foreign_close %d\n", rigsim_close(foreign));
    }
    /* A new handle does not answer for the old one's token. */
    {
        RigSimHandle *again = NULL;
        r = rigsim_open(instance, 10.0, &again);
        printf("reopen %d\n", r);
        printf("old_token_after_reopen %d\n", rigsim_receive(shared, &s));
        printf("new_token %d\n", rigsim_counts(again, &received, &gaps));
        printf("close_new %d\n", rigsim_close(again));
    }
    printf("close_null %d\n", rigsim_close(NULL));
    return failures == 0 ? 0 : 1;
}
