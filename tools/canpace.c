/* SPDX-License-Identifier: MIT */
/*
 * canpace.c - send a candump -l log on a CAN interface at the log's own
 * pace: the sensor side of `make bench-live` and the player of the live
 * suite (tests/live/livebus.py).
 *
 *   canpace [-s START_US] [-l LATENESS_FILE] [-p PRIO] [-c CPU] [-k KEEP_US]
 *           [-a SECONDS]... IFACE LOG
 *
 * Each frame is sent at start + (its stamp - the first stamp), with
 * clock_nanosleep(TIMER_ABSTIME) on CLOCK_MONOTONIC: no drift over a long
 * run and no bunching, where canplayer polls on a 1 ms gap and sends what
 * has fallen due in bursts. The whole log is read before the first frame
 * goes out, so no file read (9p in the test guest) stalls the sending.
 * Lines are read with the daemon's own candump parser (libbucketd's
 * candump.c); only data frames are sent, other lines are skipped.
 *
 * Why C and not python-can: in the QEMU/TCG guest of the live suite a
 * Python sender stalled for up to 150 ms and then sent a burst; a plain
 * absolute-time sleep loop with nothing else to do keeps the schedule to
 * the emulator's own scheduling delays.
 *
 *   -s START_US  CLOCK_MONOTONIC time (us) of the log's first frame, so a
 *                caller can time its own actions (link down, SIGTERM) on
 *                the same clock; default 10 ms after the log is read.
 *   -l FILE      write one line per frame of the log: its lateness (us,
 *                write time - due time), 0 if sent or 1 if refused, and the
 *                schedule's total shift so far (us, see -k).
 *   -c CPU       run on that CPU only. vcan delivers a frame to the
 *                receiving sockets from the softirq of the CPU that sent
 *                it, through that CPU's backlog; a sender that moves
 *                between CPUs while one CPU's softirq work is deferred (to
 *                ksoftirqd, in a busy guest) has its frames delivered out
 *                of stamp order, which no real interface does (one device,
 *                one receive queue). bucketd, which takes a frame stamped
 *                after a tick as proof that the earlier ones are in, then
 *                runs the tick without a frame stamped before it.
 *   -k KEEP_US   keep the log's spacing rather than its schedule: a frame
 *                written more than KEEP_US late shifts every later frame by
 *                its lateness. Without it a player that was held up (the
 *                emulator did not run it) sends what fell due in one burst:
 *                samples stamped microseconds apart that were taken 5 ms
 *                apart, which no sensor does. With it the bus sees a pause
 *                (a late sensor, which the daemon must flag) and then the
 *                trace again at its own pace.
 *   -a SECONDS   print "at SECONDS" on stdout (flushed) when the trace
 *                reaches SECONDS from its first frame, before sending the
 *                frame due then (after the last frame for later marks): the
 *                caller's cue for an action at that point of the trace
 *                (link down, SIGTERM), however far -k has shifted it.
 *   -p PRIO      run under SCHED_FIFO at PRIO and lock memory (the sensors
 *                of a real machine are hardware the daemon cannot starve);
 *                a warning, not a failure, where that is not permitted.
 *
 * A frame the interface refuses (link down: ENETDOWN) is counted and
 * dropped, as a real bus would lose it; the player goes on. Prints the
 * frames sent and refused and the worst send lateness at the end.
 *
 * A test tool: built by `make bench-live` and tests/live/run.sh, never
 * installed.
 */
#define _GNU_SOURCE
#include <errno.h>
#include <limits.h>
#include <net/if.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>

#include "bucketd/canbus.h"
#include "bucketd/candump.h"

/* How long a full send queue is retried before the frame counts as
 * refused: vcan has no queue to fill, so this is a guard, not a policy. */
#define ENOBUFS_RETRY_US 100000

struct item {
	long long t_us;  /* stamp in the log */
	struct can_frame f;
	long long late_us;
	long long shift_us;
	int refused;
};

/*
 * One log line -> stamp in us and kernel frame; 0, or -1 for a line that is
 * not a data frame (blank, comment, malformed, remote or error frame). The
 * daemon's own candump reader (src/candump.c) does the parsing, so the
 * player reads a log exactly as bucketd --replay does.
 */
static int parse(const char *line, long long *t_us, struct can_frame *f)
{
	struct bkd_candump_line cl;

	if (candump_parse_line(line, &cl, NULL, 0) != BKD_CANDUMP_FRAME || cl.sf.f.rtr ||
	    cl.sf.f.error)
		return -1;
	canbus_frame_to_kernel(&cl.sf.f, f);
	*t_us = (long long)cl.sf.t_us;
	return 0;
}

static long long mono_us(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (long long)ts.tv_sec * 1000000 + ts.tv_nsec / 1000;
}

static struct item *load(FILE *in, size_t *count)
{
	struct item *v = NULL, *nv;
	size_t n = 0, cap = 0;
	char line[256];
	struct item it;

	while (fgets(line, sizeof(line), in)) {
		memset(&it, 0, sizeof(it));
		if (parse(line, &it.t_us, &it.f))
			continue;
		if (n == cap) {
			cap = cap ? 2 * cap : 4096;
			nv = realloc(v, cap * sizeof(*v));
			if (!nv) {
				free(v);
				return NULL;
			}
			v = nv;
		}
		v[n++] = it;
	}
	*count = n;
	return v ? v : calloc(1, sizeof(*v));
}

/* 0 sent, 1 refused by the interface, -1 a real error. */
static int send_frame(int fd, const struct can_frame *f)
{
	long long give_up = mono_us() + ENOBUFS_RETRY_US;

	while (write(fd, f, sizeof(*f)) != (ssize_t)sizeof(*f)) {
		struct timespec pause = { 0, 100000 };

		if (errno == EINTR)
			continue;
		if (errno == ENETDOWN || errno == ENXIO || errno == ENODEV)
			return 1;
		if (errno != ENOBUFS && errno != EAGAIN)
			return -1;
		if (mono_us() > give_up)
			return 1;
		nanosleep(&pause, NULL);
	}
	return 0;
}

static void realtime(int prio)
{
	struct sched_param sp = { .sched_priority = prio };

	if (sched_setscheduler(0, SCHED_FIFO, &sp) < 0)
		fprintf(stderr, "canpace: SCHED_FIFO %d not permitted (%s): normal priority\n", prio,
			strerror(errno));
	if (mlockall(MCL_CURRENT | MCL_FUTURE) < 0)
		fprintf(stderr, "canpace: mlockall: %s\n", strerror(errno));
}

/* The command line. */
struct opts {
	const char *late_path; /* -l */
	long long t0;          /* -s, -1: 10 ms after the log is read */
	long long keep_us;     /* -k, -1: keep the schedule */
	int prio, cpu;         /* -p (0: normal), -c (-1: any) */
	/* -a, in order of time; no more marks than arguments: sized by
	 * argc, not by a limit (make demo cues its progress line every half
	 * second) */
	long long *marks;
	size_t n_marks;
	const char *iface, *log;
};

/* Insert mark m into o's sorted list. */
static void add_mark(struct opts *o, long long m)
{
	size_t j = o->n_marks++;

	while (j > 0 && o->marks[j - 1] > m) {
		o->marks[j] = o->marks[j - 1];
		j--;
	}
	o->marks[j] = m;
}

/* 0, or -1 for a usage error. */
static int parse_args(int argc, char **argv, struct opts *o)
{
	int opt;

	while ((opt = getopt(argc, argv, "s:l:p:c:k:a:")) != -1) {
		switch (opt) {
		case 's':
			o->t0 = strtoll(optarg, NULL, 10);
			break;
		case 'l':
			o->late_path = optarg;
			break;
		case 'p':
			o->prio = atoi(optarg);
			break;
		case 'c':
			o->cpu = atoi(optarg);
			break;
		case 'k':
			o->keep_us = strtoll(optarg, NULL, 10);
			break;
		case 'a':
			add_mark(o, (long long)(strtod(optarg, NULL) * 1e6));
			break;
		default:
			return -1;
		}
	}
	if (argc - optind != 2)
		return -1;
	o->iface = argv[optind];
	o->log = argv[optind + 1];
	return 0;
}

/* A raw CAN socket bound to iface, receiving nothing, on CPU cpu (if >=
 * 0); -1 with the reason printed. */
static int open_socket(const char *iface, int cpu)
{
	struct sockaddr_can addr = { .can_family = AF_CAN };
	int fd = socket(PF_CAN, SOCK_RAW, CAN_RAW);

	addr.can_ifindex = (int)if_nametoindex(iface);
	if (fd < 0 || !addr.can_ifindex || bind(fd, (struct sockaddr *)&addr, sizeof(addr)) < 0) {
		perror("canpace: socket");
		return -1;
	}
	/* Send only: receive nothing, so the socket queue never fills. */
	setsockopt(fd, SOL_CAN_RAW, CAN_RAW_FILTER, NULL, 0);
	if (cpu >= 0) {
		cpu_set_t set;

		CPU_ZERO(&set);
		CPU_SET(cpu, &set);
		if (sched_setaffinity(0, sizeof(set), &set) < 0) {
			fprintf(stderr, "canpace: cannot run on CPU %d: %s\n", cpu, strerror(errno));
			return -1;
		}
	}
	return fd;
}

/* What play() did. */
struct tally {
	unsigned long sent, refused;
	long long worst, shift;
};

/* Print the -a marks up to rel (us from the first frame) not yet printed. */
static void print_marks(const struct opts *o, size_t *next, long long rel)
{
	for (; *next < o->n_marks && o->marks[*next] <= rel; (*next)++) {
		printf("at %.6f\n", (double)o->marks[*next] / 1e6);
		fflush(stdout);
	}
}

/* Send v[0..n) on fd at the log's pace from o->t0; 0, or -1 on a write
 * error (printed). */
static int play(int fd, struct item *v, size_t n, const struct opts *o, struct tally *ty)
{
	size_t next_mark = 0;

	for (size_t i = 0; i < n; i++) {
		long long rel = v[i].t_us - v[0].t_us;
		long long due = o->t0 + ty->shift + rel;
		struct timespec ts = { .tv_sec = due / 1000000, .tv_nsec = (due % 1000000) * 1000 };
		int rc;

		while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL) == EINTR)
			;
		print_marks(o, &next_mark, rel);
		v[i].late_us = mono_us() - due;
		if (o->keep_us >= 0 && v[i].late_us > o->keep_us)
			ty->shift += v[i].late_us;
		v[i].shift_us = ty->shift;
		rc = send_frame(fd, &v[i].f);
		if (rc < 0) {
			perror("canpace: write");
			return -1;
		}
		v[i].refused = rc;
		if (rc)
			ty->refused++;
		else
			ty->sent++;
		if (v[i].late_us > ty->worst)
			ty->worst = v[i].late_us;
	}
	/* the marks after the last frame */
	print_marks(o, &next_mark, LLONG_MAX);
	return 0;
}

/* The -l file: a line per frame; 0, or -1 (printed). */
static int write_lateness(const char *path, const struct item *v, size_t n)
{
	FILE *lf = fopen(path, "w");

	if (!lf) {
		perror(path);
		return -1;
	}
	for (size_t i = 0; i < n; i++)
		fprintf(lf, "%lld %d %lld\n", v[i].late_us, v[i].refused, v[i].shift_us);
	if (fclose(lf)) {
		perror(path);
		return -1;
	}
	return 0;
}

int main(int argc, char **argv)
{
	struct opts o = { .t0 = -1, .keep_us = -1, .cpu = -1 };
	struct tally ty = { 0 };
	struct item *v;
	size_t n;
	FILE *in;
	int fd;

	o.marks = calloc((size_t)argc, sizeof(*o.marks));
	if (!o.marks) {
		fprintf(stderr, "canpace: out of memory\n");
		return 1;
	}
	if (parse_args(argc, argv, &o)) {
		fprintf(stderr, "usage: canpace [-s START_US] [-l LATENESS_FILE] [-p PRIO] [-c CPU] "
			"[-k KEEP_US] [-a SECONDS]... IFACE LOG\n");
		return 2;
	}
	in = fopen(o.log, "r");
	if (!in) {
		perror(o.log);
		return 1;
	}
	v = load(in, &n);
	fclose(in);
	if (!v) {
		fprintf(stderr, "canpace: out of memory reading %s\n", o.log);
		return 1;
	}
	fd = open_socket(o.iface, o.cpu);
	if (fd < 0)
		return 1;
	if (o.prio > 0)
		realtime(o.prio);
	if (o.t0 < 0)
		o.t0 = mono_us() + 10000;
	if (play(fd, v, n, &o, &ty) || (o.late_path && write_lateness(o.late_path, v, n)))
		return 1;
	fprintf(stderr, "canpace: %lu frames sent, %lu refused, worst send lateness %.3f ms, "
		"schedule shifted by %.3f ms\n", ty.sent, ty.refused, (double)ty.worst / 1000.0,
		(double)ty.shift / 1000.0);
	free(v);
	return 0;
}
