/* SPDX-License-Identifier: MIT */
/*
 * dbcdump.c - the DBC reader (dbcfile.h) from the command line, a test
 * tool (tests/py/test_dbc_property.py), never installed.
 *
 *   dbcdump --list FILE.dbc       the tables as parsed, one line each:
 *     M NAME id=0xID ext=0|1 dlc=N j1939=0|1
 *     S MESSAGE.SIGNAL start=N len=N be=0|1 signed=0|1 factor=F offset=F
 *       min=F max=F unit="U" mux=-|M|mN type=0|1|2 mappable=0|1
 *                                                (F printed with %.17g)
 *   dbcdump FILE.dbc [LOG]        decode a candump -l log (default stdin):
 *     for each frame and each message it matches exactly, one line per
 *     signal the frame carries (a multiplexed one only under its
 *     multiplexor's value): MESSAGE.SIGNAL raw=R phys=F
 *     j1939=valid|indicator|error|na
 *     (R sign-extended for signed integer signals, a float's bits),
 *     or MESSAGE.SIGNAL short when the frame is too short for the
 *     signal.
 *   dbcdump --pgn FILE.dbc [LOG]  the same, matching by J1939 PGN and
 *     source address.
 *   dbcdump --frames FILE.dbc [LOG]  as the first, with a line "F N"
 *     before the signals of the log's Nth frame (1, 2, ...).
 * Exit status 0, 1 on a refused DBC or log line (reason on stderr), 2 on
 * usage.
 */
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/candump.h"
#include "bucketd/dbcfile.h"

static struct bkd_dbc db;

static const char *range_name(enum bkd_j1939_range r)
{
	switch (r) {
	case BKD_J1939_VALID: return "valid";
	case BKD_J1939_INDICATOR: return "indicator";
	case BKD_J1939_ERROR: return "error";
	case BKD_J1939_NOT_AVAILABLE: return "na";
	}
	return "?";
}

static void list(void)
{
	for (size_t i = 0; i < db.n_msg; i++) {
		const struct bkd_dbc_message *m = &db.msg[i];

		printf("M %s id=0x%" PRIX32 " ext=%d dlc=%u j1939=%d\n", m->name, m->id,
		       m->extended, m->dlc, m->j1939);
		for (unsigned k = 0; k < m->signal_count; k++) {
			const struct bkd_dbc_signal *s = &db.sig[m->first_signal + k];

			char mux[16] = "-", why[1024];

			if (s->mux == BKD_DBC_MULTIPLEXOR)
				snprintf(mux, sizeof(mux), "M");
			else if (s->mux == BKD_DBC_MULTIPLEXED)
				snprintf(mux, sizeof(mux), "m%u", (unsigned)s->mux_value);
			printf("S %s.%s start=%u len=%u be=%d signed=%d factor=%.17g offset=%.17g "
			       "min=%.17g max=%.17g unit=\"%s\" mux=%s type=%u mappable=%d\n", m->name,
			       s->name, s->start, s->length, s->big_endian, s->is_signed, s->factor,
			       s->offset, s->minimum, s->maximum, s->unit, mux, s->value_type,
			       dbc_mappable(&db, s, why, sizeof(why)) == 0);
		}
	}
}

static void decode(const struct bkd_frame *f, enum bkd_dbc_match how)
{
	for (size_t i = 0; i < db.n_msg; i++) {
		const struct bkd_dbc_message *m = &db.msg[i];

		if (!dbc_frame_matches(m, how, f))
			continue;
		for (unsigned k = 0; k < m->signal_count; k++) {
			const struct bkd_dbc_signal *s = &db.sig[m->first_signal + k];
			uint64_t raw;

			if (!dbc_frame_has(s, dbc_multiplexor(&db, m), f))
				continue;
			if (!dbc_raw(s, f->data, f->len, &raw)) {
				printf("%s.%s short\n", m->name, s->name);
				continue;
			}
			if (s->is_signed && s->value_type == BKD_DBC_INTEGER)
				printf("%s.%s raw=%" PRId64, m->name, s->name, dbc_raw_signed(s, raw));
			else
				printf("%s.%s raw=%" PRIu64, m->name, s->name, raw);
			printf(" phys=%.17g j1939=%s\n", dbc_physical(s, raw),
			       range_name(dbc_j1939_range(s, raw)));
		}
	}
}

int main(int argc, char **argv)
{
	enum bkd_dbc_match how = BKD_DBC_MATCH_ID;
	bool listing = false, frames = false;
	char err[512], line[1024];
	FILE *in = stdin;
	int a = 1, n = 0, n_frames = 0;

	if (a < argc && strcmp(argv[a], "--list") == 0) {
		listing = true;
		a++;
	} else if (a < argc && strcmp(argv[a], "--pgn") == 0) {
		how = BKD_DBC_MATCH_PGN_SA;
		a++;
	} else if (a < argc && strcmp(argv[a], "--frames") == 0) {
		frames = true;
		a++;
	}
	if (a >= argc || argc - a > 2 || (listing && argc - a != 1)) {
		fprintf(stderr, "usage: dbcdump --list FILE.dbc | dbcdump [--pgn|--frames] FILE.dbc [LOG]\n");
		return 2;
	}
	if (dbc_load(argv[a], &db, err, sizeof(err)) != 0) {
		fprintf(stderr, "dbcdump: %s\n", err);
		return 1;
	}
	if (listing) {
		list();
		return 0;
	}
	if (argc - a == 2 && !(in = fopen(argv[a + 1], "r"))) {
		perror(argv[a + 1]);
		return 1;
	}
	while (fgets(line, sizeof(line), in)) {
		struct bkd_candump_line l;

		n++;
		switch (candump_parse_line(line, &l, err, sizeof(err))) {
		case BKD_CANDUMP_FRAME:
			if (frames)
				printf("F %d\n", ++n_frames);
			decode(&l.sf.f, how);
			break;
		case BKD_CANDUMP_BLANK:
			break;
		case BKD_CANDUMP_BAD:
			fprintf(stderr, "dbcdump: line %d: %s\n", n, err);
			return 1;
		}
	}
	if (in != stdin)
		fclose(in);
	return 0;
}
