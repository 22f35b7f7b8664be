/* SPDX-License-Identifier: MIT */
/*
 * canecho.c - the smallest useful CAN responder, the baseline of
 * `make bench-live`.
 *
 *   canecho IFACE IN_ID OUT_ID
 *
 * Waits for a frame with identifier IN_ID (hex, 29-bit if > 0x7ff) and
 * sends one frame with OUT_ID and the same data back. It does what
 * bucketd's live loop does at the socket level (blocking read, one write)
 * and nothing else, so the latency a recorder sees from its input to its
 * output is what the kernel, the scheduler and the emulator cost; bucketd's
 * latency is judged against it in the same run (tools/bench-live.sh,
 * docs/performance.md). It runs until killed.
 *
 * A test tool: built by `make bench-live`, never installed.
 */
#include <errno.h>
#include <net/if.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/socket.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>

static int parse_id(const char *s, canid_t *id)
{
	char *end;
	unsigned long v;

	errno = 0;
	v = strtoul(s, &end, 16);
	if (errno || *end || end == s || v > CAN_EFF_MASK)
		return -1;
	*id = v > CAN_SFF_MASK ? (canid_t)v | CAN_EFF_FLAG : (canid_t)v;
	return 0;
}

int main(int argc, char **argv)
{
	struct sockaddr_can addr = { .can_family = AF_CAN };
	struct can_filter filter;
	struct can_frame frame;
	canid_t in_id, out_id;
	unsigned long echoed = 0;
	int fd;

	if (argc != 4 || parse_id(argv[2], &in_id) || parse_id(argv[3], &out_id)) {
		fprintf(stderr, "usage: canecho IFACE IN_ID OUT_ID (hex identifiers)\n");
		return 2;
	}
	fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
	if (fd < 0) {
		perror("canecho: socket");
		return 1;
	}
	addr.can_ifindex = (int)if_nametoindex(argv[1]);
	if (!addr.can_ifindex) {
		fprintf(stderr, "canecho: no interface %s\n", argv[1]);
		return 1;
	}
	/* Let the kernel drop everything else, as bucketd's filters do. */
	filter.can_id = in_id;
	filter.can_mask = (in_id & CAN_EFF_FLAG) ? (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_EFF_MASK)
						 : (CAN_EFF_FLAG | CAN_RTR_FLAG | CAN_SFF_MASK);
	if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, &filter, sizeof(filter)) < 0 ||
	    bind(fd, (struct sockaddr *)&addr, sizeof(addr)) < 0) {
		perror("canecho: bind");
		return 1;
	}

	/* No signal handling: SIGTERM from the bench script ends the process,
	 * and a blocked read() needs no cleanup. */
	for (;;) {
		ssize_t n = read(fd, &frame, sizeof(frame));

		if (n < 0) {
			if (errno == EINTR)
				continue;
			perror("canecho: read");
			return 1;
		}
		if (n != (ssize_t)sizeof(frame))
			continue;
		frame.can_id = out_id;
		if (write(fd, &frame, sizeof(frame)) != (ssize_t)sizeof(frame)) {
			perror("canecho: write");
			return 1;
		}
		if (++echoed % 10000 == 0)
			fprintf(stderr, "canecho: %lu frames echoed\n", echoed);
	}
}
