"""Publishing a target stream with its original timing (times --speed; 0: as
fast as possible), stamping utime and seq, while recording everything the daemon
publishes, stamped on arrival, into an LCM log. The sent targets go into the
same log (on the target channel, stamped at sending) so that `report` can match
answers to targets."""
import json
import sys
import time

import lcm

from . import ReplayError, __version__
from .lcmtypes import command_t, configuration_t, target_pose_t

# The recording's own record of the replay: one event, JSON, written last.
META_CHANNEL = "PCC_REPLAY_META"


def now_us():
    return int(time.time() * 1e6)


class Recorder:
    def __init__(self, lc, log, settings):
        self.log = log
        self.configs = 0
        self.statuses = 0
        self.actuators = 0
        for ch, attr in ((settings.channel_configuration, "configs"), (settings.channel_status, "statuses"),
                         (settings.channel_actuators, "actuators")):
            sub = lc.subscribe(ch, self._handler(ch, attr))
            sub.set_queue_capacity(100000)  # answers arrive at the daemon's rate; keep them all

    def _handler(self, channel, attr):
        def on_message(ch, data):
            self.log.write_event(now_us(), channel, data)
            setattr(self, attr, getattr(self, attr) + 1)
        return on_message


def _progress(i, n, start):
    if not sys.stderr.isatty():
        return
    frac = i / n
    bar = "#" * int(30 * frac)
    sys.stderr.write(f"\r[{bar:<30}] {i}/{n} targets, {time.monotonic() - start:5.1f} s")
    if i == n:
        sys.stderr.write("\n")
    sys.stderr.flush()


def enable_if_asked(lc, settings, wait_s=1.0):
    """A daemon with daemon.require_enable answers DISABLED until ENABLE: send
    it (a replay stands in for the operator; docs/daemon.md). Returns True when
    ENABLE was sent. Listens up to wait_s for the daemon's mode; a daemon in
    ESTOP, FAULT or WAITING_FOR_STATE is left alone (the report shows it)."""
    seen = []

    def on_config(ch, data):
        seen.append(configuration_t.decode(data).status)

    sub = lc.subscribe(settings.channel_configuration, on_config)
    end = time.monotonic() + wait_s
    try:
        while not seen and time.monotonic() < end:
            lc.handle_timeout(20)
        if not seen or seen[-1] != configuration_t.DISABLED:
            return False
        m = command_t()
        m.utime, m.seq, m.command = now_us(), 1, command_t.ENABLE
        lc.publish(settings.channel_command, m.encode())
        sys.stderr.write("pcc-replay: the daemon is DISABLED (daemon.require_enable): sent ENABLE\n")
        end = time.monotonic() + wait_s
        while seen[-1] == configuration_t.DISABLED and time.monotonic() < end:
            lc.handle_timeout(20)
        return True
    finally:
        lc.unsubscribe(sub)


def play(stream, url, settings, record_path, speed=1.0, drain_s=0.5, target_channel=None):
    """Returns (sent, configs received). Ctrl-C stops sending and keeps the recording.
    Targets go out on target_channel (default: the config's), re-stamped with
    the send time and a fresh seq. The recording also gets, last, one event on
    META_CHANNEL: the tool, the speed and each target's lateness against its
    schedule (the sender's own delay: a stalled sender hides latency, so the
    report shows it)."""
    target_channel = target_channel or settings.channel_target
    if speed < 0:
        raise ReplayError("--speed must be >= 0 (0: as fast as possible)")
    lc = lcm.LCM(url) if url else lcm.LCM()
    enable_if_asked(lc, settings)
    log = lcm.EventLog(str(record_path), "w", overwrite=True)
    rec = Recorder(lc, log, settings)
    sent = 0
    lateness_us = []
    start = time.monotonic()  # the schedule: immune to the wall clock stepping (NTP)
    t_first = stream[0][0]
    try:
        for i, (t, position, orientation) in enumerate(stream):
            due = start + ((t - t_first) / speed if speed > 0 else 0.0)
            while True:
                wait = due - time.monotonic()
                if wait <= 0:
                    break
                lc.handle_timeout(max(0, int(wait * 1000) - 1) if wait > 0.002 else 0)
            m = target_pose_t()
            m.utime, m.seq = now_us(), i
            m.position, m.orientation = position, orientation
            data = m.encode()
            lc.publish(target_channel, data)
            log.write_event(m.utime, settings.channel_target, data)
            lateness_us.append(max(0, int((time.monotonic() - due) * 1e6)) if speed > 0 else 0)
            sent += 1
            while lc.handle_timeout(0) > 0:
                pass
            if i % 100 == 0 or i + 1 == len(stream):
                _progress(i + 1, len(stream), start)
        end = time.monotonic() + drain_s
        while time.monotonic() < end:
            lc.handle_timeout(10)
    except KeyboardInterrupt:
        sys.stderr.write(f"\npcc-replay: interrupted after {sent} targets; the recording is kept\n")
    finally:
        meta = {"tool": "pcc-replay", "version": __version__, "speed": speed, "targets": sent,
                "target_channel": target_channel, "sender_lateness_us": lateness_us}
        log.write_event(now_us(), META_CHANNEL, json.dumps(meta).encode())
        log.close()
    return sent, rec.configs
