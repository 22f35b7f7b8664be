/* SPDX-License-Identifier: MIT */
/*
 * notify.h - the service manager protocol (sd_notify through libsystemd):
 * READY, STATUS, WATCHDOG, RELOADING, STOPPING.
 *
 * Outside systemd (no $NOTIFY_SOCKET) every call is a no-op, so bucketd
 * behaves the same from a shell, a test or a unit.
 */
#ifndef BUCKETD_NOTIFY_H
#define BUCKETD_NOTIFY_H

#include <stdbool.h>
#include <stdint.h>

/* STATUS= is refreshed about this often. */
#define BKD_NOTIFY_STATUS_US 1000000u

struct bkd_notify {
	bool active;              /* a service manager listens */
	uint64_t watchdog_us;     /* WatchdogSec in us, 0 if off */
	uint64_t ping_every_us;   /* half of it */
	uint64_t last_ping_us;    /* monotonic */
	uint64_t last_status_us;  /* monotonic */
	uint64_t pings;
};

/* Find out whether and how to talk to systemd (sd_watchdog_enabled). */
void notify_init(struct bkd_notify *n, uint64_t now_mono_us);

/* READY=1 (and the first STATUS): call once the loop runs. */
void notify_ready(struct bkd_notify *n, uint64_t now_mono_us, const char *status);

/* Ping WATCHDOG=1 if half the interval has passed. Call from the main loop
 * only, after real work, so a stalled loop stops the pings. */
void notify_watchdog(struct bkd_notify *n, uint64_t now_mono_us);

/* Whether a STATUS= refresh is due (about 1 Hz); then notify_status(). */
bool notify_status_due(const struct bkd_notify *n, uint64_t now_mono_us);
void notify_status(struct bkd_notify *n, uint64_t now_mono_us, const char *status);

/* RELOADING=1 before a SIGHUP reload, READY=1 after it. */
void notify_reloading(struct bkd_notify *n, uint64_t now_mono_us);
void notify_reloaded(struct bkd_notify *n, uint64_t now_mono_us, const char *status);

/* STOPPING=1 on the way out. */
void notify_stopping(struct bkd_notify *n);

#endif
