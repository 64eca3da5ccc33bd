# Shared by the SocketCAN suite's scripts (sourced). Readiness by sentinel frames instead of
# sleeps: candump is ready once it has logged a sentinel sent after it started, and has
# logged everything before a second sentinel once that one is in its log. The sentinels use
# ID 7FE, which no rig-sim frame has and the daemon's command filter (0x200-0x20F) ignores;
# the checks skip them.
SENTINEL_ID=7FE

fail() { echo "socketcan: FAIL: $*" >&2; exit 1; }

# sentinel LOG MARK: sends 7FE#MARK on vcan0 until LOG holds it (10 s at most).
sentinel() {
    local log=$1 mark=$2
    for _ in $(seq 100); do
        cansend vcan0 "$SENTINEL_ID#$mark"
        grep -q "$SENTINEL_ID#$mark\$" "$log" 2>/dev/null && return 0
        sleep 0.1
    done
    fail "candump never logged the sentinel $SENTINEL_ID#$mark in $log"
}

# dump_start LOG [IFACE]: candump -L into LOG, returns once it logs; sets $dump.
dump_start() {
    # A large receive buffer (-r, forced as root): a busy VM must not make candump drop frames;
    # -d: where it drops some all the same, it says how many in the log (tests/socketcan/capture.py).
    candump -d -r 8388608 -L "${2:-vcan0}" > "$1" 2>> "$1.err" &
    dump=$!
    pids+=("$dump")
    sentinel "$1" 5E
}

# dump_stop LOG: once candump has logged all before a closing sentinel, stops it.
dump_stop() {
    sentinel "$1" ED
    kill "$dump" 2>/dev/null || true
    wait "$dump" 2>/dev/null || true
}

# until_status INSTANCE TEXT: polls `rig-sim ctl INSTANCE status` until it shows TEXT.
until_status() {
    local inst=$1 text=$2 now
    for _ in $(seq 200); do
        # Into a variable first: with pipefail, grep -q leaving early would fail the pipe.
        now=$("$bin/rig-sim" ctl "$inst" status 2>&1 || true)
        case "$now" in *"$text"*) return 0 ;; esac
        sleep 0.1
    done
    fail "ctl status of $inst never showed '$text'; its last answer: $now"
}

# tick_of INSTANCE: the daemon's tick now (from `rig-sim ctl INSTANCE status`), 0 if no answer.
tick_of() {
    local now
    now=$("$bin/rig-sim" ctl "$1" status 2>/dev/null || true)
    now=$(printf '%s\n' "$now" | sed -n 's/.*, tick \([0-9]*\).*/\1/p')
    echo "${now:-0}"
}

# until_line FILE TEXT PID [TRIES]: waits (0.1 s a try, 1200 tries unless given) until FILE
# holds a line matching TEXT (grep), failing at once if PID ends first.
until_line() {
    local file=$1 text=$2 pid=$3 tries=${4:-1200}
    for _ in $(seq "$tries"); do
        grep -q "$text" "$file" 2>/dev/null && return 0
        kill -0 "$pid" 2>/dev/null || break
        sleep 0.1
    done
    grep -q "$text" "$file" 2>/dev/null || fail "no '$text' in $file: $(tail -5 "$file")"
}

# until_taken INSTANCE N DAEMON_PID: waits until the daemon has taken N CAN command frames,
# applied, refused, rejected or held back (`rig-sim ctl INSTANCE counters`).
until_taken() {
    local inst=$1 want=$2 pid=$3 now taken=0
    for _ in $(seq 300); do
        now=$("$bin/rig-sim" ctl "$inst" counters 2>/dev/null || true)
        taken=$(printf '%s\n' "$now" | tr ' ' '\n' | awk -F= '$1 == "applied" || $1 == "refused" || $1 == "rejected-can" || $1 == "held-back-can" { n += $2 } END { print n + 0 }')
        [ "$taken" -ge "$want" ] && return 0
        kill -0 "$pid" 2>/dev/null || fail "the daemon ended before it took $want frames"
        sleep 0.1
    done
    fail "the daemon took $taken of $want frames: $now"
}
