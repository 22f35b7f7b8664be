/* SPDX-License-Identifier: MIT */
/*
 * canopen.c - NMT Start and the heartbeat consumer for CANopen sensors
 * (see canopen.h).
 */
#include <string.h>

#include "bucketd/canopen.h"

#define SFF_MASK 0x7FFu
#define STATE_MASK 0x7Fu /* bit 7 of a heartbeat is the toggle of node guarding */

void canopen_init(struct canopen_node *n, uint8_t id)
{
	memset(n, 0, sizeof(*n));
	n->id = id;
	n->start_due = true;
}

bool canopen_on_frame(struct canopen_node *n, const struct bkd_stamped_frame *sf)
{
	const struct bkd_frame *f = &sf->f;

	if (f->extended || f->error || f->rtr || f->fd || f->len < 1 ||
	    f->id != CANOPEN_HEARTBEAT_ID + n->id)
		return false;
	n->heard = true;
	n->heard_us = sf->t_us;
	n->state = f->data[0] & STATE_MASK;
	n->lost = false;
	if (n->state == CANOPEN_STATE_BOOTUP) {
		n->boots++;
		n->start_due = true;
	}
	return true;
}

size_t canopen_on_tick(struct canopen_node *n, uint64_t t, uint64_t timeout_us,
		       struct bkd_frame *out)
{
	uint64_t from;
	bool lost;

	if (!n->watching) {
		n->watching = true;
		n->since_us = t;
	}
	from = n->heard ? n->heard_us : n->since_us;
	lost = t > from && t - from > timeout_us;
	if (lost && !n->lost)
		n->start_due = true;
	n->lost = lost;
	/* A Start lost on the bus, or one that reached the node before it was
	 * ready, leaves it Pre-operational: start it again, once a timeout. */
	if (!lost && n->heard && n->state == CANOPEN_STATE_PREOPERATIONAL &&
	    t - n->started_us >= timeout_us)
		n->start_due = true;
	if (!n->start_due)
		return 0;
	n->start_due = false;
	n->starts++;
	n->started_us = t;
	memset(out, 0, sizeof(*out));
	out->id = CANOPEN_NMT_ID;
	out->len = 2;
	out->data[0] = CANOPEN_NMT_START;
	out->data[1] = n->id;
	return 1;
}

bool canopen_fault(const struct canopen_node *n)
{
	return n->lost || (n->heard && n->state != CANOPEN_STATE_OPERATIONAL);
}

struct bkd_filter canopen_filter(const struct canopen_node *n)
{
	return (struct bkd_filter){ CANOPEN_HEARTBEAT_ID + n->id, SFF_MASK, false };
}
