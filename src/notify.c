// SPDX-License-Identifier: MIT
/*
 * notify.c - sd_notify(3) for Type=notify units.
 *
 * The watchdog interval comes from sd_watchdog_enabled() (WATCHDOG_USEC,
 * checked against WATCHDOG_PID); pings go out at half of it, as
 * sd_watchdog_enabled(3) recommends, and only from the loop that does the
 * work: a stuck tracker or a blocked loop then lets systemd restart us.
 */
#include <stdio.h>
#include <stdlib.h>

#include <systemd/sd-daemon.h>

#include "bucketd/log.h"
#include "bucketd/notify.h"

void notify_init(struct bkd_notify *n, uint64_t now_mono_us)
{
	uint64_t usec = 0;
	int rc;

	n->active = getenv("NOTIFY_SOCKET") != NULL;
	n->watchdog_us = 0;
	n->ping_every_us = 0;
	n->last_ping_us = now_mono_us;
	n->last_status_us = 0;
	n->pings = 0;
	/* unset_environment = 0: a reload re-reads nothing from here, and a
	 * child (none today) would not inherit a watchdog it cannot serve
	 * anyway because WATCHDOG_PID names us. */
	rc = sd_watchdog_enabled(0, &usec);
	if (rc > 0 && usec > 0) {
		n->watchdog_us = usec;
		n->ping_every_us = usec / 2;
		log_info("watchdog: %.3f s, pinging every %.3f s", (double)usec / 1e6,
			 (double)n->ping_every_us / 1e6);
	} else if (rc < 0) {
		log_warn("watchdog: bad WATCHDOG_USEC/WATCHDOG_PID in the environment, ignored");
	}
}

void notify_ready(struct bkd_notify *n, uint64_t now_mono_us, const char *status)
{
	n->last_status_us = now_mono_us; /* this STATUS counts as the refresh */
	if (!n->active)
		return;
	sd_notifyf(0, "READY=1\nSTATUS=%s", status);
}

void notify_watchdog(struct bkd_notify *n, uint64_t now_mono_us)
{
	if (!n->ping_every_us || now_mono_us - n->last_ping_us < n->ping_every_us)
		return;
	sd_notify(0, "WATCHDOG=1");
	n->last_ping_us = now_mono_us;
	n->pings++;
}

bool notify_status_due(const struct bkd_notify *n, uint64_t now_mono_us)
{
	return n->active && now_mono_us - n->last_status_us >= BKD_NOTIFY_STATUS_US;
}

void notify_status(struct bkd_notify *n, uint64_t now_mono_us, const char *status)
{
	n->last_status_us = now_mono_us;
	if (!n->active)
		return;
	sd_notifyf(0, "STATUS=%s", status);
}

void notify_reloading(struct bkd_notify *n, uint64_t now_mono_us)
{
	if (!n->active)
		return;
	/* MONOTONIC_USEC lets systemd >= 253 match the reload to its
	 * request (Type=notify-reload); older ones ignore it. */
	sd_notifyf(0, "RELOADING=1\nMONOTONIC_USEC=%llu\nSTATUS=reloading configuration",
		   (unsigned long long)now_mono_us);
}

void notify_reloaded(struct bkd_notify *n, uint64_t now_mono_us, const char *status)
{
	notify_ready(n, now_mono_us, status);
}

void notify_stopping(struct bkd_notify *n)
{
	if (!n->active)
		return;
	sd_notify(0, "STOPPING=1\nSTATUS=stopping");
}
