/* SPDX-License-Identifier: MIT */
/*
 * canopen.h - the CANopen master's share of bucketd for a sensor that is a
 * CANopen node ([inputs] X_canopen_node, docs/sensors.md): NMT Start and a
 * heartbeat consumer (CiA 301). A CANopen sensor sends its PDOs only in
 * Operational, and it boots into Pre-operational: without an NMT master
 * on the bus nothing arrives.
 *
 *   NMT Start     id 0x000, data 01 <node>: sent at the first tick, after
 *                 the node's boot-up message, after its heartbeat was
 *                 lost, and again once a heartbeat timeout while its
 *                 heartbeat says Pre-operational (a Start lost, or taken
 *                 by a node not yet ready); a Stopped node stays
 *                 Stopped
 *   heartbeat     id 0x700 + node, data <state>: 00 boot-up, 04 Stopped,
 *                 05 Operational, 7F Pre-operational
 *
 * A node is at fault (a sensor fault, as SensorStatus != ok) while its
 * heartbeat is missing for longer than the timeout (from the first tick
 * until the first one) or says a state other than Operational.
 *
 * Pure: frames and times in, frames out; driven by the engine, so a replay
 * sends the NMT frames at the ticks the live run sent them.
 */
#ifndef BUCKETD_CANOPEN_H
#define BUCKETD_CANOPEN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bucketd/can_frame.h"

#define CANOPEN_NODE_MIN 1
#define CANOPEN_NODE_MAX 127
#define CANOPEN_NMT_ID 0x000u
#define CANOPEN_NMT_START 0x01u
#define CANOPEN_HEARTBEAT_ID 0x700u /* + node */
#define CANOPEN_STATE_BOOTUP 0x00u
#define CANOPEN_STATE_OPERATIONAL 0x05u
#define CANOPEN_STATE_PREOPERATIONAL 0x7Fu

struct canopen_node {
	uint8_t id;           /* CANOPEN_NODE_MIN..CANOPEN_NODE_MAX */
	bool watching;        /* a tick has run: since_us is valid */
	uint64_t since_us;    /* the first tick */
	bool heard;           /* a heartbeat since init */
	uint64_t heard_us;    /* the newest heartbeat's time */
	uint8_t state;        /* the state it said (bit 7, the toggle, cleared) */
	bool lost;            /* missing past the timeout at the last tick */
	bool start_due;       /* an NMT Start goes out at the next tick */
	uint64_t started_us;  /* the tick of the newest NMT Start */
	uint32_t starts;      /* NMT Starts sent */
	uint32_t boots;       /* boot-up messages seen */
};

/* Node id, watching from the first tick on, with an NMT Start due then. */
void canopen_init(struct canopen_node *n, uint8_t id);

/* Whether f is n's heartbeat (then taken: its state, and a boot-up makes
 * an NMT Start due). A remote request or a frame without data is not. */
bool canopen_on_frame(struct canopen_node *n, const struct bkd_stamped_frame *sf);

/* At tick time t: judge the heartbeat (a loss, or Pre-operational a
 * timeout after the last Start, makes an NMT Start due) and write the due
 * NMT Start into *out. Returns the frames written, 0 or 1. */
size_t canopen_on_tick(struct canopen_node *n, uint64_t t, uint64_t timeout_us,
		       struct bkd_frame *out);

/* At fault as of the last tick and the heartbeats since: lost, or a
 * heartbeat that says a state other than Operational. */
bool canopen_fault(const struct canopen_node *n);

/* The input filter for n's heartbeat. */
struct bkd_filter canopen_filter(const struct canopen_node *n);

#endif
