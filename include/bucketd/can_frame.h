/* SPDX-License-Identifier: MIT */
/*
 * can_frame.h - a CAN frame as the pure core sees it: no kernel headers.
 * The shell converts to and from struct can_frame (linux/can.h).
 */
#ifndef BUCKETD_CAN_FRAME_H
#define BUCKETD_CAN_FRAME_H

#include <stdbool.h>
#include <stdint.h>

struct bkd_frame {
	uint32_t id;      /* 11- or 29-bit identifier, no flag bits */
	bool extended;    /* 29-bit identifier */
	bool error;       /* an error frame (id holds the CAN_ERR_* class bits) */
	bool rtr;         /* remote request */
	bool fd;          /* a CAN FD frame (refused by the engine; data cut to 8) */
	uint8_t len;      /* data length 0..8 */
	uint8_t data[8];
};

/* The error class of an error frame that reports the controller restarted
 * after bus-off (linux/can/error.h CAN_ERR_RESTARTED): the bus is back. */
#define BKD_CAN_ERR_RESTARTED 0x100u

/* A frame with its time: microseconds since the Unix epoch (the socket's
 * receive timestamp live, the log's timestamp in replay). */
struct bkd_stamped_frame {
	uint64_t t_us;
	struct bkd_frame f;
};

/* An input filter: frames whose id & mask equals id & mask, of the given
 * format. The core says which frames it wants; the shell turns these into
 * kernel filters (canbus.h). */
struct bkd_filter {
	uint32_t id;
	uint32_t mask;
	bool extended;
};

#endif
