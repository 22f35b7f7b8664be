/* SPDX-License-Identifier: MIT */
/*
 * canpace.c - send a candump -l log on a CAN interface at the log's own
 * pace, the sensor side of `make bench-live`.
 *
 *   canpace IFACE LOG
 *
 * Each frame is sent at start + (its stamp - the first stamp), with
 * clock_nanosleep(TIMER_ABSTIME) on CLOCK_MONOTONIC: no drift over a long
 * run and no bunching, where canplayer polls on a 1 ms gap and sends what
 * has fallen due in bursts. Only the forms the sensor logs use are read:
 * "(sec.usec) if ID#HEX" with a 3- or 8-digit identifier; other lines are
 * skipped. Prints the frames sent and the worst send lateness at the end.
 *
 * A test tool: built by `make bench-live`, never installed.
 */
#include <errno.h>
#include <net/if.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>

static int hexval(int c)
{
	if (c >= '0' && c <= '9')
		return c - '0';
	if (c >= 'A' && c <= 'F')
		return c - 'A' + 10;
	if (c >= 'a' && c <= 'f')
		return c - 'a' + 10;
	return -1;
}

/* "(sec.usec) if ID#HEX" -> stamp in us and frame; 0 or -1. */
static int parse(const char *line, long long *t_us, struct can_frame *f)
{
	const char *hash = strchr(line, '#');
	long long sec, usec;
	char ident[16], data[32];
	unsigned long id;
	size_t i, n;
	char *end;
	int m;

	m = sscanf(line, "(%lld.%6lld) %*s %15[0-9A-Fa-f]#%31[0-9A-Fa-f]", &sec, &usec, ident, data);
	if (m < 3 || !hash)
		return -1;
	if (m == 3) {
		/* "ID#" only: no data; anything else there (R, ##) is not ours */
		if (!(hash[1] == '\0' || hash[1] == '\n' || hash[1] == '\r'))
			return -1;
		data[0] = '\0';
	}
	id = strtoul(ident, &end, 16);
	n = strlen(data);
	if (*end || (strlen(ident) != 3 && strlen(ident) != 8) || n % 2 || n > 16)
		return -1;
	memset(f, 0, sizeof(*f));
	f->can_id = strlen(ident) == 8 ? (canid_t)id | CAN_EFF_FLAG : (canid_t)id;
	f->can_dlc = (unsigned char)(n / 2);
	for (i = 0; i < n / 2; i++)
		f->data[i] = (unsigned char)(hexval(data[2 * i]) << 4 | hexval(data[2 * i + 1]));
	*t_us = sec * 1000000 + usec;
	return 0;
}

static long long mono_us(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (long long)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

int main(int argc, char **argv)
{
	struct sockaddr_can addr = { .can_family = AF_CAN };
	long long t0_log = -1, t0 = 0, worst = 0, t_us;
	unsigned long sent = 0;
	struct can_frame f;
	char line[256];
	FILE *in;
	int fd;

	if (argc != 3) {
		fprintf(stderr, "usage: canpace IFACE LOG\n");
		return 2;
	}
	in = fopen(argv[2], "r");
	if (!in) {
		perror(argv[2]);
		return 1;
	}
	fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);
	addr.can_ifindex = (int)if_nametoindex(argv[1]);
	if (fd < 0 || !addr.can_ifindex || bind(fd, (struct sockaddr *)&addr, sizeof(addr)) < 0) {
		perror("canpace: socket");
		return 1;
	}
	/* Send only: receive nothing, so the socket queue never fills. */
	setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, NULL, 0);

	while (fgets(line, sizeof(line), in)) {
		long long due;
		struct timespec ts;

		if (parse(line, &t_us, &f))
			continue;
		if (t0_log < 0) {
			t0_log = t_us;
			t0 = mono_us() + 10000;
		}
		due = t0 + (t_us - t0_log);
		ts.tv_sec = due / 1000000;
		ts.tv_nsec = (due % 1000000) * 1000;
		while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR)
			;
		/* A full send queue on vcan is not expected; retry briefly. */
		while (write(fd, &f, sizeof(f)) != (ssize_t)sizeof(f)) {
			if (errno != ENOBUFS && errno != EAGAIN) {
				perror("canpace: write");
				return 1;
			}
			struct timespec pause = { 0, 100000 };

			nanosleep(&pause, NULL);
		}
		if (mono_us() - due > worst)
			worst = mono_us() - due;
		sent++;
	}
	fprintf(stderr, "canpace: %lu frames sent, worst send lateness %.3f ms\n", sent,
		(double)worst / 1000.0);
	return 0;
}
