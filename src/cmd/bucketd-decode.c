/* SPDX-License-Identifier: MIT */
/*
 * bucketd-decode - show bucketd's CAN frames as readable lines, from a live
 * interface or from a candump -l log: the C counterpart of
 * `candump -L can0 | python3 -m cantools decode dbc/bucketd.dbc`, for a
 * gateway without Python. See bucketd-decode(1).
 *
 *   (1700000000.123456) can0 18FF1081#A086010000000000 :: BoomCylinder(Stroke: 1.00000 m, SensorStatus: 0)
 *
 * J1939 network management and diagnostics (address claims, requests,
 * one-frame DM1/DM2, the BAM transport, NACK) are named with their
 * fields; frames that are not bucketd's are shown raw, as the line alone.
 * With --format csv|jsonl it writes a table instead: one row per output
 * tick, the columns the signals of the tick's messages in the DBC
 * (ticktable.h).
 * The live socket only ever receives: this tool never sends on the bus.
 */
#include <errno.h>
#include <getopt.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/can_frame.h"
#include "bucketd/canbus.h"
#include "bucketd/candump.h"
#include "bucketd/config.h"
#include "bucketd/dbcfile.h"
#include "bucketd/frames.h"
#include "bucketd/inputs.h"
#include "bucketd/j1939.h"
#include "bucketd/log.h"
#include "bucketd/ticktable.h"

#define PROG "bucketd-decode"

static void usage(FILE *to)
{
	fprintf(to,
		"usage: " PROG " [-o] [-n COUNT] [-c CONFIG] [--dbc FILE] -i IFACE\n"
		"       " PROG " [-o] [-n COUNT] [-c CONFIG] [--dbc FILE] [FILE | -]\n"
		"       " PROG " --format csv|jsonl [-n COUNT] [-i IFACE | FILE | -]\n"
		"       " PROG " --columns\n"
		"Decode bucketd's CAN frames (dbc/bucketd.dbc) into readable lines with\n"
		"message and signal names, values and units, or into a table of its ticks.\n"
		"\n"
		"  -c, --config CONFIG    also decode the sensor frames CONFIG's [inputs] maps:\n"
		"                         MESSAGE.SIGNAL=value unit, then the input's value\n"
		"      --dbc FILE         also decode every message of this DBC by its identifier\n"
		"  -i, --interface IFACE  read live from a SocketCAN interface (raw socket,\n"
		"                         receive only; error frames included)\n"
		"  FILE                   read a candump -l or -ta log; '-' or none: standard input\n"
		"  -o, --only-ours        leave out frames that are not bucketd's\n"
		"  -n, --count COUNT      stop after COUNT frames (with --format: rows)\n"
		"  -f, --format FORMAT    csv or jsonl: one row per output tick, a column per\n"
		"                         signal of BucketAngles, BucketRates, BucketTip,\n"
		"                         BucketTip3D and TrackerStatus, in SI units\n"
		"      --columns          print the table's columns (name,unit,type) and exit\n"
		"  -h, --help             this text\n"
		"\n"
		"Each frame is printed as its candump -l line; bucketd's frames are followed\n"
		"by ' :: ' and the decoded message, malformed ones by ' :: ! ' and the reason:\n"
		"  (1700000000.123456) can0 18FF1081#A086010000000000 :: BoomCylinder(Stroke: 1.00000 m, SensorStatus: 0)\n"
		"Outputs are recognised with any source address. Unparsable log lines are\n"
		"reported on standard error with their line number and skipped.\n"
		"Tables: Time (s since the epoch), then each signal by its name, or as\n"
		"Message.Signal where several of the messages have that name; a message the\n"
		"tick did not send leaves its columns empty (csv) or null (jsonl).\n"
		"Exit status: 0 done, 1 input or output error, 2 usage.\n");
}

struct opts {
	const char *ifname;
	const char *path;
	bool only_ours;
	unsigned long long count; /* 0: no limit */
	const char *config;       /* -c: its [inputs] */
	const char *dbc;          /* --dbc */
	int format;               /* --format: an enum bkd_tick_format, or -1 */
	bool columns;             /* --columns */
};

/* --format: the columns, and the scratch space of their DBC parse. */
static struct bkd_tick_table table;
static struct bkd_dbc table_db;

/* The sensors' DBC and mapping (-c, --dbc), loaded once. */
static struct bkd_config inputs_cfg;
static struct bkd_dbc foreign_db;
static bool have_foreign_db;

/* Append "MESSAGE.SIGNAL=value unit" of s in f to buf at *used. */
static void put_signal(const struct bkd_dbc_message *m, const struct bkd_dbc_signal *s,
		       const struct bkd_frame *f, char *buf, size_t len, size_t *used)
{
	uint64_t raw;
	int n;

	if (*used >= len)
		return;
	if (!dbc_raw(s, f->data, f->len, &raw))
		n = snprintf(buf + *used, len - *used, "%s%s.%s=? (short frame)", *used ? ", " : "",
			     m->name, s->name);
	else
		n = snprintf(buf + *used, len - *used, "%s%s.%s=%.10g%s%s", *used ? ", " : "", m->name,
			     s->name, dbc_physical(s, raw), s->unit[0] ? " " : "", s->unit);
	*used += n > 0 ? (size_t)n : 0;
}

/* The mapped inputs f carries, by their DBC names and as bucketd reads
 * them; -1 when it carries none. */
static int describe_mapped(const struct bkd_frame *f, char *buf, size_t len)
{
	size_t used = 0;
	bool any = false;

	buf[0] = '\0';
	for (int i = 0; i < BKD_INPUT_COUNT && inputs_cfg.inputs.present; i++) {
		const struct bkd_input_map *m = &inputs_cfg.inputs.in[i];
		double v = 0.0;
		int why, n;

		if (!inputs_matches(m, f))
			continue;
		any = true;
		put_signal(&m->msg, &m->sig, f, buf, len, &used);
		if (m->has_status)
			put_signal(&m->msg, &m->status, f, buf, len, &used);
		why = inputs_read(m, f, &v);
		if (used >= len)
			break;
		if (why >= 0)
			n = snprintf(buf + used, len - used, " -> %s: %s", bkd_input_to_string((enum bkd_input)i),
				     bkd_reject_to_string((enum bkd_reject)why));
		else
			n = snprintf(buf + used, len - used, " -> %s=%.6f %s", bkd_input_to_string((enum bkd_input)i),
				     v, i < BKD_CYL_COUNT ? "m" : "rad");
		used += n > 0 ? (size_t)n : 0;
	}
	return any ? 0 : -1;
}

/* Every signal of the --dbc message f is a frame of; -1 for none. */
static int describe_dbc(const struct bkd_frame *f, char *buf, size_t len)
{
	size_t used = 0;

	buf[0] = '\0';
	for (size_t i = 0; have_foreign_db && i < foreign_db.n_msg; i++) {
		const struct bkd_dbc_message *m = &foreign_db.msg[i];

		if (!dbc_frame_matches(m, BKD_DBC_MATCH_ID, f))
			continue;
		for (unsigned k = 0; k < m->signal_count; k++)
			if (dbc_frame_has(&foreign_db.sig[m->first_signal + k],
					  dbc_multiplexor(&foreign_db, m), f))
				put_signal(m, &foreign_db.sig[m->first_signal + k], f, buf, len, &used);
		return 0;
	}
	return -1;
}

static int load_foreign(const struct opts *o)
{
	char err[BKD_ERR_MAX];

	if (o->config && config_load(o->config, &inputs_cfg, err, sizeof(err))) {
		fprintf(stderr, PROG ": %s\n", err);
		return -1;
	}
	if (o->config && !inputs_cfg.inputs.present)
		fprintf(stderr, PROG ": %s has no [inputs]: nothing more to decode\n", o->config);
	if (o->dbc) {
		if (dbc_load(o->dbc, &foreign_db, err, sizeof(err))) {
			fprintf(stderr, PROG ": %s\n", err);
			return -1;
		}
		have_foreign_db = true;
	}
	return 0;
}

/* The J1939 frames bucketd sends and answers (docs/j1939.md), by their
 * PGN; -1 for any other. */
static int describe_j1939(const struct bkd_frame *f, char *buf, size_t len)
{
	const uint8_t *d = f->data;
	struct j1939_request r;
	struct j1939_id id;
	uint64_t name;
	uint8_t sa;

	if (!f->extended || f->error || f->rtr || f->fd)
		return -1;
	if (j1939_claim_parse(f, &name, &sa)) {
		if (sa == J1939_ADDR_NULL)
			return snprintf(buf, len, "J1939 CannotClaim(NAME 0x%016llX)",
					(unsigned long long)name);
		return snprintf(buf, len, "J1939 AddressClaimed(NAME 0x%016llX, SA 0x%02X)",
				(unsigned long long)name, sa);
	}
	j1939_id_unpack(f->id, &id);
	if (j1939_request_parse(f, J1939_ADDR_NULL, &r))
		return snprintf(buf, len, "J1939 Request(PGN %u, from 0x%02X to 0x%02X)",
				(unsigned)r.pgn, r.requester, id.da);
	if ((id.pgn == J1939_PGN_DM1 || id.pgn == J1939_PGN_DM2) && f->len == 8)
		return snprintf(buf, len, "J1939 %s(lamps 0x%02X, SPN %u, FMI %u, OC %u)",
				id.pgn == J1939_PGN_DM1 ? "DM1" : "DM2", d[0],
				(unsigned)(d[2] | d[3] << 8 | (d[4] >> 5) << 16), d[4] & 0x1Fu,
				d[5] & 0x7Fu);
	if (id.pgn == J1939_PGN_TP_CM && f->len == 8 && d[0] == J1939_TP_CTRL_BAM)
		return snprintf(buf, len, "J1939 TP.CM(BAM, %u bytes, %u packets, PGN %u)",
				(unsigned)(d[1] | d[2] << 8), d[3], (unsigned)(d[5] | d[6] << 8 | d[7] << 16));
	if (id.pgn == J1939_PGN_TP_DT && f->len == 8)
		return snprintf(buf, len, "J1939 TP.DT(%u)", d[0]);
	if (id.pgn == J1939_PGN_ACK && f->len == 8 && d[0] == 1)
		return snprintf(buf, len, "J1939 NACK(PGN %u, to 0x%02X)",
				(unsigned)(d[5] | d[6] << 8 | d[7] << 16), d[4]);
	return -1;
}

static void print_row(const struct opts *o, const struct bkd_tick_row *r)
{
	char line[4096];
	int n = tick_table_format(&table, r, (enum bkd_tick_format)o->format, line, sizeof(line));

	fwrite(line, 1, n < (int)sizeof(line) ? (size_t)n : sizeof(line) - 1, stdout);
}

/* Take one frame into the table; true when a row was printed. */
static bool show_row(const struct opts *o, const struct bkd_stamped_frame *sf)
{
	struct bkd_tick_row r;

	if (!tick_table_feed(&table, sf, &r))
		return false;
	print_row(o, &r);
	return true;
}

/* The table's last row and, with -n, whether COUNT rows are out. */
static void end_table(const struct opts *o, unsigned long long shown)
{
	struct bkd_tick_row r;

	if (o->format >= 0 && (!o->count || shown < o->count) && tick_table_flush(&table, &r))
		print_row(o, &r);
}

/* Print one frame; returns false when it was left out. */
static bool show(const struct opts *o, const struct bkd_stamped_frame *sf, const char *ifname)
{
	char line[BKD_CANDUMP_LINE_MAX];
	char text[512], mapped[512];
	int n;

	if (o->format >= 0)
		return show_row(o, sf);
	n = frames_describe(&sf->f, text, sizeof(text));
	if (n < 0 && frames_lookup(sf->f.id, sf->f.extended) == BKD_MSG_NONE)
		n = describe_j1939(&sf->f, text, sizeof(text));
	if (n < 0 && !sf->f.error && (describe_mapped(&sf->f, mapped, sizeof(mapped)) == 0 ||
				     describe_dbc(&sf->f, mapped, sizeof(mapped)) == 0)) {
		memcpy(text, mapped, sizeof(text));
		n = (int)strlen(text);
	}
	if (n < 0 && o->only_ours && frames_lookup(sf->f.id, sf->f.extended) == BKD_MSG_NONE &&
	    !sf->f.error)
		return false;
	candump_format_line(sf, ifname, line, sizeof(line));
	if (n >= 0)
		printf("%s :: %s\n", line, text);
	else if (sf->f.error)
		printf("%s :: ! error frame, class 0x%08X\n", line, (unsigned)sf->f.id);
	else if (frames_lookup(sf->f.id, sf->f.extended) != BKD_MSG_NONE)
		printf("%s :: ! %s\n", line, text);
	else
		printf("%s\n", line);
	return true;
}

static int decode_log(const struct opts *o)
{
	FILE *in = stdin;
	char *buf = NULL;
	size_t cap = 0;
	unsigned long long lineno = 0, bad = 0, shown = 0, first_bad = 0, frames = 0;
	int rc = 0;

	if (o->path && strcmp(o->path, "-") != 0) {
		in = fopen(o->path, "r");
		if (!in) {
			fprintf(stderr, PROG ": %s: %s\n", o->path, strerror(errno));
			return 1;
		}
	}
	while (getline(&buf, &cap, in) >= 0) {
		struct bkd_candump_line l;
		char err[160];

		lineno++;
		switch (candump_parse_line(buf, &l, err, sizeof(err))) {
		case BKD_CANDUMP_FRAME:
			frames++;
			if (show(o, &l.sf, l.ifname) && o->count && ++shown >= o->count)
				goto done;
			break;
		case BKD_CANDUMP_BLANK:
			break;
		default:
			/* Every bad line is worth a note here: this is an
			 * inspection tool, read by a person. */
			fprintf(stderr, PROG ": %s:%llu: %s\n", o->path ? o->path : "-", lineno, err);
			if (!bad++)
				first_bad = lineno;
			break;
		}
	}
	if (ferror(in)) {
		fprintf(stderr, PROG ": %s: read error: %s\n", o->path ? o->path : "-", strerror(errno));
		rc = 1;
	}
done:
	end_table(o, shown);
	if (bad)
		fprintf(stderr, PROG ": %llu bad line(s) skipped, the first at line %llu\n", bad, first_bad);
	if (bad && !frames) {
		/* Nothing could be read: a log candump wrote without absolute
		 * time, or not a log at all; the reason is on the first line. */
		fprintf(stderr, PROG ": %s: no line could be read\n", o->path ? o->path : "-");
		rc = 1;
	}
	free(buf);
	if (in != stdin)
		fclose(in);
	return rc;
}

/* Wait for the socket to be readable; false on an error (EINTR retried). */
static bool wait_readable(int fd)
{
	struct pollfd p = { .fd = fd, .events = POLLIN };

	for (;;) {
		if (poll(&p, 1, -1) >= 0)
			return true;
		if (errno != EINTR)
			return false;
	}
}

/* Live, through the daemon's SocketCAN module (canbus.h): every frame,
 * error frames included, with the kernel's receive time stamps. */
static int decode_live(const struct opts *o)
{
	struct bkd_canbus bus;
	char err[128];
	unsigned long long shown = 0;
	int rc = 0;

	if (canbus_init(&bus, o->ifname, err, sizeof(err))) {
		fprintf(stderr, PROG ": %s\n", err);
		return 1;
	}
	canbus_receive_all(&bus);
	/* The daemon's module logs an interface it cannot open and retries;
	 * this tool says so once and stops. */
	log_set_level(BKD_LOG_ERR);
	if (!canbus_service(&bus, 0)) {
		fprintf(stderr, PROG ": %s: %s\n", o->ifname,
			canbus_down_reason(&bus) ? canbus_down_reason(&bus) : "cannot open");
		return 1;
	}
	while (wait_readable(bus.fd)) {
		struct bkd_stamped_frame sf;
		int n = canbus_recv(&bus, &sf, 0);

		if (n < 0) {
			fprintf(stderr, PROG ": %s: %s\n", o->ifname, canbus_down_reason(&bus));
			rc = 1;
			break;
		}
		if (n == 0)
			continue;
		if (show(o, &sf, o->ifname)) {
			fflush(stdout);
			if (o->count && ++shown >= o->count)
				break;
		}
		if (ferror(stdout))
			break;
	}
	end_table(o, shown);
	canbus_close(&bus);
	return rc;
}

/* Reads the command line into o; returns -1 to go on, else an exit status. */
static int parse_args(int argc, char **argv, struct opts *o)
{
	static const struct option longopts[] = {
		{ "interface", required_argument, NULL, 'i' },
		{ "only-ours", no_argument, NULL, 'o' },
		{ "count", required_argument, NULL, 'n' },
		{ "config", required_argument, NULL, 'c' },
		{ "dbc", required_argument, NULL, 'D' },
		{ "format", required_argument, NULL, 'f' },
		{ "columns", no_argument, NULL, 'C' },
		{ "help", no_argument, NULL, 'h' },
		{ NULL, 0, NULL, 0 },
	};
	int c;

	while ((c = getopt_long(argc, argv, "i:on:c:f:h", longopts, NULL)) != -1) {
		switch (c) {
		case 'i':
			o->ifname = optarg;
			break;
		case 'o':
			o->only_ours = true;
			break;
		case 'c':
			o->config = optarg;
			break;
		case 'D':
			o->dbc = optarg;
			break;
		case 'f':
			o->format = bkd_tick_format_from_string(optarg);
			if (o->format < 0) {
				fprintf(stderr, PROG ": --format: expected csv or jsonl, got '%s'\n", optarg);
				return 2;
			}
			break;
		case 'C':
			o->columns = true;
			break;
		case 'n': {
			char *end;

			errno = 0;
			o->count = strtoull(optarg, &end, 10);
			if (errno || end == optarg || *end || optarg[0] == '-' || o->count == 0) {
				fprintf(stderr, PROG ": --count: expected a positive number, got '%s'\n", optarg);
				return 2;
			}
			break;
		}
		case 'h':
			usage(stdout);
			return 0;
		default:
			usage(stderr);
			return 2;
		}
	}
	return -1;
}

/* The checks across options; -1 when they agree, else the exit status. */
static int check_args(int argc, char **argv, struct opts *o)
{
	if (optind < argc)
		o->path = argv[optind++];
	if (optind < argc || (o->ifname && o->path)) {
		fprintf(stderr, PROG ": give one interface (-i) or one log file\n");
		usage(stderr);
		return 2;
	}
	if (o->ifname && strlen(o->ifname) >= IF_NAMESIZE) {
		fprintf(stderr, PROG ": %s: interface name too long\n", o->ifname);
		return 2;
	}
	if (o->format >= 0 && (o->config || o->dbc || o->only_ours)) {
		fprintf(stderr, PROG ": --format tables bucketd's own outputs: no -c, --dbc or -o\n");
		return 2;
	}
	return -1;
}

/* --format and --columns: the table's columns, from the compiled-in DBC. */
static int load_table(const struct opts *o)
{
	char err[BKD_ERR_MAX];
	char schema[8192];
	int n;

	if (o->format < 0 && !o->columns)
		return -1;
	if (tick_table_init(&table, &table_db, err, sizeof(err))) {
		fprintf(stderr, PROG ": %s\n", err);
		return 1;
	}
	if (o->columns) {
		n = tick_table_schema(&table, schema, sizeof(schema));
		fputs(schema, stdout);
		return n < (int)sizeof(schema) ? 0 : 1;
	}
	n = tick_table_header(&table, (enum bkd_tick_format)o->format, schema, sizeof(schema));
	fputs(schema, stdout);
	return n < (int)sizeof(schema) ? -1 : 1;
}

int main(int argc, char **argv)
{
	struct opts o = { .format = -1 };
	int rc;

	rc = parse_args(argc, argv, &o);
	if (rc < 0)
		rc = check_args(argc, argv, &o);
	if (rc >= 0)
		return rc;
	rc = load_table(&o);
	if (rc < 0 && load_foreign(&o))
		rc = 1;
	if (rc < 0)
		rc = o.ifname ? decode_live(&o) : decode_log(&o);
	if (fflush(stdout) != 0 || ferror(stdout)) {
		fprintf(stderr, PROG ": standard output: %s\n", strerror(errno));
		rc = 1;
	}
	return rc;
}
