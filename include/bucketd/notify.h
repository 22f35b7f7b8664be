/* SPDX-License-Identifier: MIT */
/*
 * notify.h - the service manager protocol of sd_notify(3), spoken directly
 * (no libsystemd): READY, STATUS, WATCHDOG, RELOADING, STOPPING.
 *
 * Outside systemd (no $NOTIFY_SOCKET) every call is a no-op, so bucketd
 * behaves the same from a shell, a test or a unit.
 */
#ifndef BUCKETD_NOTIFY_H
#define BUCKETD_NOTIFY_H

#include <stdbool.h>
#include <stdint.h>
#include <sys/socket.h>
#include <sys/types.h>
#include <sys/un.h>

/* STATUS= is refreshed about this often. */
#define BKD_NOTIFY_STATUS_US 1000000u

/* Longest message sent: the longest is READY=1 with a STATUS= line of
 * the loop's (under 256 bytes); a longer one is cut, never split. */
#define BKD_NOTIFY_MSG_MAX 512

struct bkd_notify {
	bool active;              /* a service manager listens */
	int fd;                   /* AF_UNIX datagram socket, -1 if none */
	struct sockaddr_un addr;  /* $NOTIFY_SOCKET */
	socklen_t addr_len;
	bool failing;             /* the last send failed (and was logged) */
	uint64_t send_failures;   /* messages that could not be sent */
	uint64_t watchdog_us;     /* WatchdogSec in us, 0 if off */
	uint64_t ping_every_us;   /* half of it */
	uint64_t last_ping_us;    /* monotonic */
	uint64_t last_status_us;  /* monotonic */
	uint64_t pings;
};

/*
 * The value of $NOTIFY_SOCKET as an address: "/path" (a socket in the file
 * system) or "@name" (Linux's abstract namespace, '@' read as the leading
 * NUL). 0 and *sa, *len set; -1 with a reason in why (static text) if the
 * value is empty, neither form, or too long for sun_path.
 */
int notify_parse_address(const char *value, struct sockaddr_un *sa, socklen_t *len,
			 const char **why);

/*
 * $WATCHDOG_USEC and $WATCHDOG_PID (either may be NULL: unset), read as
 * sd_watchdog_enabled(3) reads them: 1 and *usec if the watchdog is on for
 * process self, 0 if it is off or meant for another process, -1 if a value
 * is malformed (not a decimal number, 0, or out of range).
 */
int notify_parse_watchdog(const char *usec_value, const char *pid_value, pid_t self,
			  uint64_t *usec);

/* Find out whether and how to talk to systemd (from the environment) and
 * open the socket. */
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

/* STOPPING=1 on the way out; the last call: it closes the socket. */
void notify_stopping(struct bkd_notify *n);

#endif
