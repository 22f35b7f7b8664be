/* SPDX-License-Identifier: MIT */
/* test_dbcfile.c - the DBC reader: the subset it accepts, what it refuses
 * and where, bit extraction, J1939 ranges and frame matching. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "bucketd/dbcfile.h"

/* One per test file, parsed into again by each test. */
static struct bkd_dbc db;

static const char GOOD[] =
	"VERSION \"sensors 1\"\n"                                     /* 1 */
	"\n"
	"NS_ :\n"
	"\tNS_DESC_\n"
	"\tCM_\n"                                                     /* 5 */
	"\n"
	"BS_:\n"
	"\n"
	"BU_: MH BUCKETD\n"
	"\n"                                                          /* 10 */
	"BO_ 2566848770 MH_Position: 8 MH\n"
	" SG_ Position : 0|16@1+ (0.1,0) [0|6425.5] \"mm\" BUCKETD\n"
	" SG_ Speed : 16|16@1- (1,0) [-32768|32767] \"mm/s\" BUCKETD,MH\n"
	" SG_ Status : 32|8@1+ (1,0) [0|255] \"\" Vector__XXX\n"
	"\n"                                                          /* 15 */
	"BO_ 385 TPDO1: 6 Vector__XXX\n"
	" SG_ Pos : 7|32@0- (0.005,-12.5) [0|0] \"mm\" Vector__XXX\n"
	"\n"
	"CM_ \"a comment; with a semicolon\n"
	"over two lines\";\n"                                         /* 20 */
	"CM_ SG_ 385 Pos \"quote \\\" inside\";\n"
	"BA_DEF_ \"ProtocolType\" STRING ;\n"
	"BA_DEF_ BO_ \"VFrameFormat\" ENUM \"StandardCAN\",\"ExtendedCAN\",\"reserved\",\"J1939PG\";\n"
	"BA_DEF_ SG_ \"SPN\" INT 0 524287;\n"
	"BA_DEF_DEF_ \"ProtocolType\" \"\";\n"                        /* 25 */
	"BA_DEF_DEF_ \"VFrameFormat\" \"StandardCAN\";\n"
	"BA_DEF_DEF_ \"SPN\" 0;\n"
	"BA_ \"ProtocolType\" \"J1939\";\n"
	"BA_ \"VFrameFormat\" BO_ 2566848770 3;\n"
	"BA_ \"SPN\" SG_ 2566848770 Position 520192;\n"                 /* 30 */
	"VAL_ 2566848770 Status 0 \"ok\" 1 \"no magnet\" ;\n"
	"SIG_VALTYPE_ 385 Pos : 0;\n";

static void parse_ok(const char *text)
{
	char err[256] = "";

	if (dbc_parse(text, "t.dbc", &db, err, sizeof(err)) != 0)
		fail_msg("refused: %s", err);
}

static void test_good_file(void **state)
{
	const struct bkd_dbc_signal *s;
	char err[256];

	(void)state;
	parse_ok(GOOD);
	assert_int_equal(db.n_msg, 2);
	assert_int_equal(db.n_sig, 4);
	assert_true(db.protocol_j1939);

	assert_string_equal(db.msg[0].name, "MH_Position");
	assert_int_equal(db.msg[0].id, 0x18FF0102);
	assert_true(db.msg[0].extended);
	assert_true(db.msg[0].j1939);
	assert_int_equal(db.msg[0].dlc, 8);
	assert_int_equal(db.msg[0].signal_count, 3);
	assert_int_equal(db.msg[0].line, 11);

	assert_int_equal(db.msg[1].id, 0x181);
	assert_false(db.msg[1].extended);
	assert_false(db.msg[1].j1939);   /* 11-bit: never J1939 by default */
	assert_int_equal(db.msg[1].dlc, 6);

	s = dbc_find(&db, "MH_Position.Speed", err, sizeof(err));
	assert_non_null(s);
	assert_int_equal(s->start, 16);
	assert_int_equal(s->length, 16);
	assert_false(s->big_endian);
	assert_true(s->is_signed);
	assert_string_equal(s->unit, "mm/s");
	assert_int_equal(s->line, 13);
	assert_ptr_equal(dbc_signal_message(&db, s), &db.msg[0]);

	s = dbc_find(&db, "TPDO1.Pos", err, sizeof(err));
	assert_non_null(s);
	assert_true(s->big_endian);
	assert_true(s->factor == 0.005);
	assert_true(s->offset == -12.5);
	assert_string_equal(s->unit, "mm");
}

/* The same file with CRLF line ends and a UTF-8 byte order mark. */
static void test_crlf_and_bom(void **state)
{
	static char text[sizeof(GOOD) * 2 + 3];
	size_t n = 0;
	char err[256];

	(void)state;
	memcpy(text, "\xEF\xBB\xBF", 3);
	n = 3;
	for (const char *p = GOOD; *p; p++) {
		if (*p == '\n')
			text[n++] = '\r';
		text[n++] = *p;
	}
	text[n] = '\0';
	parse_ok(text);
	assert_int_equal(db.n_msg, 2);
	assert_int_equal(db.n_sig, 4);
	assert_int_equal(db.msg[1].line, 16);
	assert_true(db.msg[0].j1939);
	assert_non_null(dbc_find(&db, "TPDO1.Pos", err, sizeof(err)));
	assert_string_equal(db.sig[1].unit, "mm/s");
}

static void test_find_errors(void **state)
{
	char err[256];

	(void)state;
	parse_ok(GOOD);
	assert_null(dbc_find(&db, "Nope.Position", err, sizeof(err)));
	assert_string_equal(err, "no message Nope in t.dbc");
	assert_null(dbc_find(&db, "MH_Position.Nope", err, sizeof(err)));
	assert_string_equal(err, "message MH_Position has no signal Nope in t.dbc");
	assert_null(dbc_find(&db, "MH_Position", err, sizeof(err)));
	assert_string_equal(err, "'MH_Position' is not MESSAGE.SIGNAL");
	assert_null(dbc_find(&db, "a.b.c", err, sizeof(err)));
	assert_null(dbc_find(&db, ".x", err, sizeof(err)));
	assert_null(dbc_find(&db, "MH_Position.", err, sizeof(err)));
}

/* text must be refused with exactly want. */
static void refused(const char *text, const char *want)
{
	char err[2048] = "";

	if (dbc_parse(text, "s.dbc", &db, err, sizeof(err)) == 0)
		fail_msg("accepted, wanted: %s", want);
	if (strcmp(err, want) != 0)
		fail_msg("refused with \"%s\", wanted \"%s\"", err, want);
}

#define MSG "BO_ 100 M: 8 N\n"

/* What cantools refuses too: the file, with each problem's line. */
static void test_refusals(void **state)
{
	(void)state;
	refused(" SG_ A : 0|8@1+ (1,0) [0|0] \"\" X\n",
		"s.dbc:1: SG_ outside a message (it must follow its BO_)");
	refused(MSG "CM_ \"x\";\n SG_ A : 0|8@1+ (1,0) [0|0] \"\" X\n",
		"s.dbc:3: SG_ outside a message (it must follow its BO_)");
	refused(MSG "UNKNOWN_ x : 8@1+;\n", "s.dbc:2: unknown statement UNKNOWN_");
	refused(MSG "\nCM_ \"never\nends;\n", "s.dbc:3: unterminated string for CM_");
	refused(MSG "CM_ \"ok\"\n", "s.dbc:2: CM_ without its ';': add the ';'");
	refused(MSG " SG_ A : 0|8@1+ (nan,0) [0|0] \"\" X\n",
		"s.dbc:2: signal A of M: expected a number for the factor, got 'nan'");
	refused(MSG " SG_ A : 0|8@1+ (1e999,0) [0|0] \"\" X\n",
		"s.dbc:2: signal A of M: number for the factor out of range: 1e999");
	refused(MSG " SG_ A : 0|8@1+ (0x10,0) [0|0] \"\" X\n",
		"s.dbc:2: signal A of M: malformed number for the factor: '0x10'");
	refused(MSG " SG_ A : 0|8@2+ (1,0) [0|0] \"\" X\n",
		"s.dbc:2: signal A of M: byte order must be @0 (Motorola) or @1 (Intel), got @2");
	refused(MSG " SG_ A : 0|8@1* (1,0) [0|0] \"\" X\n",
		"s.dbc:2: signal A of M: expected '+' (unsigned) or '-' (signed) after @1");
	refused(MSG " SG_ A X3 : 0|8@1+ (1,0) [0|0] \"\" X\n",
		"s.dbc:2: signal A of M: 'X3' is no multiplexer indicator (M, mN or mNM)");
	refused(MSG " SG_ A : 0|8@1+ (1,0) [0|0] \"\" X ;\n",
		"s.dbc:2: signal A of M: SG_: unexpected ';' in the receivers");
	refused("BO_ 4294967296 M: 8 N\n",
		"s.dbc:1: the message identifier 4294967296 out of range (at most 4294967295)");
	refused(MSG "BA_ \"X\" XX_ 7 3;\n", "s.dbc:2: BA_: unknown object type XX_");
	refused("BO_ 100 M: 8 N trailing\n", "s.dbc:1: BO_: unexpected 't'");
	refused("VERSION \"\"\n$\n", "s.dbc:2: unexpected '$' where a statement starts");
	refused(MSG " SG_ A : 0|32@1- (1,0) [0|0] \"\" X\nSIG_VALTYPE_ 100 A : 3;\n",
		"s.dbc:3: signal A: SIG_VALTYPE_ 3 is none of 0 (integer), 1 (float), 2 (double)");
}

/* A statement without its ';' is an error at its own line, not where a
 * later ';' would end it, and the messages after it are not lost: every
 * problem of the file is reported, in one pass. */
static void test_every_problem_reported(void **state)
{
	(void)state;
	refused("BO_ 1 A: 8 N\n"
		"CM_ BO_ 1 \"no end\"\n"                                     /* 2 */
		"BO_ 2 B: 8 N\n"
		" SG_ S : 0|8@1+ (1,0) [0|0] \"\" X\n"
		"VAL_ 2 S 0 \"off\" 1 \"on\"\n"                              /* 5 */
		"BO_ 3 C: 8 N\n"
		" SG_ T : 0|8@1+ (x,0) [0|0] \"\" X\n"                       /* 7 */
		"BA_ \"GenMsgCycleTime\" BO_ 3 100\n"                       /* 8 */
		"CM_ \"later; \";\n",
		"s.dbc:2: CM_ without its ';' (line 3 starts the next statement): add the ';'; "
		"s.dbc:5: VAL_ without its ';' (line 6 starts the next statement): add the ';'; "
		"s.dbc:7: signal T of C: expected a number for the factor, got 'x'; "
		"s.dbc:8: BA_ without its ';' (line 9 starts the next statement): add the ';'");
}

/* mapped: 0, or -1 with exactly want from dbc_mappable(). */
static void mappable(const char *ref, const char *want)
{
	char err[2048] = "";
	const struct bkd_dbc_signal *s = dbc_find(&db, ref, err, sizeof(err));

	if (!s)
		fail_msg("%s: %s", ref, err);
	if (!want) {
		if (dbc_mappable(&db, s, err, sizeof(err)) != 0)
			fail_msg("%s refused: %s", ref, err);
		return;
	}
	if (dbc_mappable(&db, s, err, sizeof(err)) == 0)
		fail_msg("%s mappable, wanted: %s", ref, want);
	if (strcmp(err, want) != 0)
		fail_msg("%s: \"%s\", wanted \"%s\"", ref, err, want);
}

/* What cantools reads and bucketd cannot map: the file is read, the
 * signal refused only when named, with the line, names, reason and
 * what to do. */
static void test_unmappable_kept(void **state)
{
	(void)state;
	parse_ok("BO_ 100 M: 2 N\n"
		 " SG_ A : 8|9@1+ (1,0) [0|0] \"\" X\n"                      /* 2 */
		 " SG_ B : 0|10@0+ (1,0) [0|0] \"\" X\n"
		 " SG_ C : 0|0@1+ (1,0) [0|0] \"\" X\n"
		 " SG_ D : 0|8@1+ (1,0) [0|0] \"\" X\n"                      /* 5 */
		 " SG_ D : 8|8@1+ (1,0) [0|0] \"\" X\n"
		 " SG_ E : 0|16@1+ (1,0) [0|0] \"\" X\n"
		 "BO_ 101 M: 8 N\n"                                          /* 8 */
		 " SG_ F : 0|8@1+ (1,0) [0|0] \"\" X\n"
		 "BO_ 2164195073 DM1: 20 N\n"                                /* 10: 0x80FECA01 */
		 " SG_ G : 0|8@1+ (1,0) [0|0] \"\" X\n"
		 "BO_ 7 FD: 64 N\n"
		 " SG_ H : 0|8@1+ (1,0) [0|0] \"a unit of more than 63 characters, which no unit of any sensor ever needs at all\" X\n"
		 "BO_ 2048 Bad: 8 N\n"                                       /* 14 */
		 " SG_ I : 0|8@1+ (1,0) [0|0] \"\" X\n"
		 "BO_ 8 Ext: 8 N\n"
		 " SG_ Mx M : 0|8@1+ (1,0) [0|0] \"\" X\n"
		 " SG_ J m1M : 8|8@1+ (1,0) [0|0] \"\" X\n"
		 " SG_ K m1 : 16|8@1+ (1,0) [0|0] \"\" X\n"
		 " SG_ F32 : 24|16@1+ (1,0) [0|0] \"\" X\n"                 /* 20 */
		 "BO_ 9 NoMux: 8 N\n"
		 " SG_ L m1 : 0|8@1+ (1,0) [0|0] \"\" X\n"
		 "SG_MUL_VAL_ 8 K Mx 1-1;\n"
		 "SIG_VALTYPE_ 8 F32 : 1;\n"
		 "SGTYPE_ x : 8@1+;\n");
	assert_int_equal(db.n_msg, 7);
	mappable("M.A", "t.dbc:2: M.A: reaches past the message's 2 bytes: correct its start bit, "
		 "length or the message's length; t.dbc:1: M.A: the message's name is given twice "
		 "in the file: rename one");
	mappable("M.B", "t.dbc:3: M.B: reaches past the message's 2 bytes: correct its start bit, "
		 "length or the message's length; t.dbc:1: M.B: the message's name is given twice "
		 "in the file: rename one");
	mappable("M.C", "t.dbc:4: M.C: length 0 bits, not 1..64: correct it; t.dbc:1: M.C: the "
		 "message's name is given twice in the file: rename one");
	mappable("M.D", "t.dbc:5: M.D: defined twice in its message: rename one; t.dbc:1: M.D: the "
		 "message's name is given twice in the file: rename one");
	mappable("DM1.G", "t.dbc:10: DM1.G: 20 bytes: a J1939 transport (multi-packet) group, "
		 "which bucketd does not reassemble: map a signal of a single-frame (at most 8 "
		 "bytes) message");
	mappable("FD.H", "t.dbc:13: FD.H: unit longer than 63 bytes: shorten it; t.dbc:12: FD.H: "
		 "64 bytes: a CAN FD frame; bucketd reads classic CAN (at most 8 bytes): map a "
		 "signal of a classic frame");
	mappable("Bad.I", "t.dbc:14: Bad.I: the message's identifier is neither 11-bit nor a "
		 "flagged 29-bit one: correct it");
	mappable("Ext.Mx", NULL);
	mappable("Ext.J", "t.dbc:18: Ext.J: extended multiplexing (mNM or SG_MUL_VAL_), which "
		 "bucketd does not read: map a signal of a simply multiplexed (M, mN) or plain message");
	mappable("Ext.K", "t.dbc:19: Ext.K: extended multiplexing (mNM or SG_MUL_VAL_), which "
		 "bucketd does not read: map a signal of a simply multiplexed (M, mN) or plain message");
	mappable("Ext.F32", "t.dbc:20: Ext.F32: SIG_VALTYPE_ says float (32 bits) or double (64 "
		 "bits), and the length is neither: correct one of them");
	mappable("NoMux.L", "t.dbc:22: NoMux.L: multiplexed (mN) in a message without a "
		 "multiplexor (M), or without its N: mark the multiplexor, give the N");
	assert_int_equal(db.msg[1].problems, BKD_DBC_P_DUP_MESSAGE);
}

/* cantools' other readings: CR line ends, // comments, a BU_ list over
 * lines, latin-1 text, long names, VFrameFormat INT, floats, simple
 * multiplexing. */
static void test_real_world_features(void **state)
{
	const struct bkd_dbc_signal *s, *mux;
	char err[256];
	uint8_t d[8] = { 2, 0x10, 0x27, 0, 0, 0, 0xC0, 0x3F };
	struct bkd_frame f = { .id = 0x18FF0001, .extended = true, .len = 8 };

	(void)state;
	memcpy(f.data, d, sizeof(d));
	parse_ok("VERSION \"\"\r// a comment line\rBU_: A B\r  C\r\tD\r"
		 "BO_ 2566848513 Short: 8 A // the sensor\r"                  /* 6 */
		 " SG_ Sel M : 0|8@1+ (1,0) [0|0] \"\" B\r"
		 " SG_ P m2 : 8|16@1+ (0.1,0) [0|0] \"\xb0\" B\r"
		 " SG_ Q m3 : 8|16@1+ (1,0) [0|0] \"\xb5m\" B\r"
		 " SG_ R : 32|32@1+ (1,0) [0|0] \"m\" B\r"                   /* 10 */
		 "BA_DEF_ BO_ \"VFrameFormat\" INT 0 3;\r"
		 "BA_DEF_ SG_ \"SystemSignalLongSymbol\" STRING;\r"
		 "BA_DEF_ BO_ \"SystemMessageLongSymbol\" STRING;\r"
		 "BA_DEF_DEF_ \"VFrameFormat\" 0;\r"
		 "BA_ \"VFrameFormat\" BO_ 2566848513 3;\r"                    /* 15 */
		 "BA_ \"SystemMessageLongSymbol\" BO_ 2566848513 \"A_Message_Name_Longer_Than_32_Characters\";\r"
		 "BA_ \"SystemSignalLongSymbol\" SG_ 2566848513 R \"Float_Signal_With_A_Long_Name_Too\";\r"
		 "SIG_VALTYPE_ 2566848513 R : 1;\r");
	assert_int_equal(db.n_msg, 1);
	assert_int_equal(db.msg[0].line, 6);
	assert_true(db.msg[0].j1939);
	assert_null(dbc_find(&db, "Short.P", err, sizeof(err)));
	s = dbc_find(&db, "A_Message_Name_Longer_Than_32_Characters.Float_Signal_With_A_Long_Name_Too",
		     err, sizeof(err));
	assert_non_null(s);
	assert_int_equal(s->line, 10);
	assert_int_equal(s->value_type, BKD_DBC_FLOAT32);
	assert_true(dbc_physical(s, 0x3FC00000u) == 1.5);
	assert_int_equal(dbc_j1939_range(s, 0xFFFFFFFFu), BKD_J1939_VALID);
	mappable("A_Message_Name_Longer_Than_32_Characters.Float_Signal_With_A_Long_Name_Too", NULL);
	s = dbc_find(&db, "A_Message_Name_Longer_Than_32_Characters.P", err, sizeof(err));
	assert_non_null(s);
	assert_string_equal(s->unit, "\xc2\xb0");  /* latin-1 degree sign, as UTF-8 */
	assert_int_equal(s->mux, BKD_DBC_MULTIPLEXED);
	assert_int_equal(s->mux_value, 2);
	mux = dbc_multiplexor(&db, &db.msg[0]);
	assert_non_null(mux);
	assert_string_equal(mux->name, "Sel");
	assert_true(dbc_frame_has(s, mux, &f));
	assert_true(dbc_frame_has(mux, mux, &f));
	assert_false(dbc_frame_has(s + 1, mux, &f));
	assert_true(dbc_unit_metres(s[1].unit) == 1e-6);
	assert_null(dbc_overlap(&db, s));
	f.data[0] = 3;
	assert_false(dbc_frame_has(s, mux, &f));
	assert_true(dbc_frame_has(s + 1, mux, &f));
	/* an NS_ list not indented: up to the name before ':' */
	parse_ok("NS_ :\nNS_DESC_\nCM_\nBA_DEF_\n\nBS_:\nBU_: A\n" MSG);
	assert_int_equal(db.n_msg, 1);
}

/* More messages and signals than a whole J1939 database has (600 and
 * 5,000, in ~2 MB with comments): read. */
static void test_large_database(void **state)
{
	const size_t size = 2200000;
	char *text = malloc(size);
	size_t n = 0;
	char err[256];

	(void)state;
	assert_non_null(text);
	for (int i = 0; i < 600; i++) {
		n += (size_t)snprintf(text + n, size - n, "BO_ %u Message_%d: 8 N\n",
				      0x80000000u | (unsigned)(0x18FE0000 + i), i);
		for (int k = 0; k < 9 - (i % 3 == 0 ? 1 : 0) - (i % 5 == 0); k++)
			n += (size_t)snprintf(text + n, size - n,
					      " SG_ Signal_%d_%d : %d|8@1+ (0.5,-10) [0|0] \"mm\" X\n",
					      i, k, (k % 8) * 8);
	}
	for (int i = 0; n + 400 < size - 1000; i++)
		n += (size_t)snprintf(text + n, size - n, "CM_ BO_ %u \"%0300d\";\n",
				      0x80000000u | (unsigned)(0x18FE0000 + i % 600), i);
	parse_ok(text);
	assert_int_equal(db.n_msg, 600);
	assert_true(db.n_sig >= 5000);
	assert_non_null(dbc_find(&db, "Message_599.Signal_599_0", err, sizeof(err)));
	free(text);
}

static void test_independent_signals_dropped(void **state)
{
	char err[256];

	(void)state;
	parse_ok("BO_ 3221225472 VECTOR__INDEPENDENT_SIG_MSG: 0 Vector__XXX\n"
		 " SG_ Orphan : 0|8@1+ (1,0) [0|0] \"\" Vector__XXX\n"
		 MSG
		 "BA_ \"GenSigStartValue\" SG_ 3221225472 Orphan 0;\n");
	assert_int_equal(db.n_msg, 1);
	assert_int_equal(db.n_sig, 0);
	assert_null(dbc_find(&db, "VECTOR__INDEPENDENT_SIG_MSG.Orphan", err, sizeof(err)));
}

/* Attribute strings of any length are fine (only short ones are ever
 * compared); a unit, which the scale may come from, must fit. */
static void test_long_strings(void **state)
{
	static char text[2048];
	char longer[300];

	(void)state;
	memset(longer, 'x', sizeof(longer) - 1);
	longer[sizeof(longer) - 1] = '\0';
	snprintf(text, sizeof(text),
		 MSG "BA_DEF_ \"DBName_%s\" STRING ;\nBA_ \"DBName\" \"%s\";\n"
		 "BA_DEF_ BO_ \"VFrameFormat\" ENUM \"%s\",\"J1939PG\";\n"
		 "BA_ \"ProtocolType\" \"J1939%s\";\n", longer, longer, longer, longer);
	parse_ok(text);
	assert_false(db.protocol_j1939);
	parse_ok(MSG " SG_ A : 0|8@1+ (1,0) [0|0] \"a unit of more than 63 characters, which no unit of any sensor ever needs at all\" X\n");
	assert_int_equal(db.sig[0].problems, BKD_DBC_P_UNIT);
}

static struct bkd_dbc_signal sig(unsigned start, unsigned length, bool big, bool is_signed)
{
	struct bkd_dbc_signal s;

	memset(&s, 0, sizeof(s));
	s.start = (uint16_t)start;
	s.length = (uint16_t)length;
	s.big_endian = big;
	s.is_signed = is_signed;
	s.factor = 1;
	return s;
}

static uint64_t raw_of(struct bkd_dbc_signal s, const uint8_t *data, size_t len)
{
	uint64_t raw;

	assert_true(dbc_raw(&s, data, len, &raw));
	return raw;
}

static void test_extraction(void **state)
{
	const uint8_t d[8] = { 0xA5, 0x6C, 0x10, 0x27, 0x00, 0x80, 0xFF, 0x01 };
	struct bkd_dbc_signal s;
	uint64_t raw;

	(void)state;
	/* Intel: bits 4..15 little-endian = 0x6CA5 >> 4 */
	assert_int_equal(raw_of(sig(4, 12, false, false), d, 8), 0x6CA);
	/* Motorola 7|16: bytes 0, 1 big-endian */
	assert_int_equal(raw_of(sig(7, 16, true, false), d, 8), 0xA56C);
	/* Motorola 3|12: the low nibble of byte 0, then byte 1 */
	assert_int_equal(raw_of(sig(3, 12, true, false), d, 8), 0x56C);
	/* a 32-bit position, 0.1 mm: 0x00002710 = 10000 */
	assert_int_equal(raw_of(sig(16, 32, false, false), d, 8), 0x00002710 | (0x80ull << 24));
	/* Motorola 0|1 is bit 0 of byte 0; 15|1 is bit 7 of byte 1 */
	assert_int_equal(raw_of(sig(0, 1, true, false), d, 8), 1);
	assert_int_equal(raw_of(sig(15, 1, true, false), d, 8), 0);
	/* 64 bits, both orders */
	assert_true(raw_of(sig(0, 64, false, false), d, 8) == 0x01FF800027106CA5ull);
	assert_true(raw_of(sig(7, 64, true, false), d, 8) == 0xA56C10270080FF01ull);

	/* sign extension and physical values */
	s = sig(40, 16, false, true);            /* 0xFF80 = -128 */
	s.factor = 0.5;
	s.offset = 10;
	raw = raw_of(s, d, 8);
	assert_int_equal(raw, 0xFF80);
	assert_int_equal(dbc_raw_signed(&s, raw), -128);
	assert_true(dbc_physical(&s, raw) == -128 * 0.5 + 10);
	s.is_signed = false;
	assert_true(dbc_physical(&s, raw) == 0xFF80 * 0.5 + 10);
	s = sig(0, 64, false, true);
	assert_true(dbc_raw_signed(&s, UINT64_MAX) == -1);
	s = sig(0, 1, false, true);
	assert_int_equal(dbc_raw_signed(&s, 1), -1);
	assert_int_equal(dbc_raw_signed(&s, 0), 0);
	s = sig(0, 64, false, false);
	assert_true(dbc_physical(&s, UINT64_MAX) == 18446744073709551616.0);
}

static void test_short_frames(void **state)
{
	const uint8_t d[8] = { 1, 2, 3, 4, 5, 6, 7, 8 };
	struct bkd_dbc_signal s = sig(16, 16, false, false);
	uint64_t raw = 99;

	(void)state;
	assert_int_equal(dbc_signal_bytes(&s), 4);
	assert_false(dbc_raw(&s, d, 3, &raw));
	assert_int_equal(raw, 0);
	assert_true(dbc_raw(&s, d, 4, &raw));
	assert_int_equal(raw, 0x0403);
	/* Motorola 23|16 covers bytes 2, 3; 0|16 covers 0 (its msb) .. 2 */
	s = sig(23, 16, true, false);
	assert_int_equal(dbc_signal_bytes(&s), 4);
	s = sig(0, 16, true, false);
	assert_int_equal(dbc_signal_bytes(&s), 3);
	assert_false(dbc_raw(&s, d, 2, &raw));
	assert_true(dbc_raw(&s, d, 3, &raw));
	assert_int_equal(raw, (1u << 15) | (2u << 7) | (3u >> 1));
}

static void test_j1939_ranges(void **state)
{
	struct bkd_dbc_signal s8 = sig(0, 8, false, false), s16 = sig(0, 16, false, false);
	struct bkd_dbc_signal s32 = sig(0, 32, false, false), s2 = sig(0, 2, false, false);
	struct bkd_dbc_signal s12 = sig(0, 12, false, false), s16s = sig(0, 16, false, true);

	(void)state;
	assert_int_equal(dbc_j1939_range(&s8, 0xFA), BKD_J1939_VALID);
	assert_int_equal(dbc_j1939_range(&s8, 0xFB), BKD_J1939_INDICATOR);
	assert_int_equal(dbc_j1939_range(&s8, 0xFE), BKD_J1939_ERROR);
	assert_int_equal(dbc_j1939_range(&s8, 0xFF), BKD_J1939_NOT_AVAILABLE);
	assert_int_equal(dbc_j1939_range(&s16, 0xFAFF), BKD_J1939_VALID);
	assert_int_equal(dbc_j1939_range(&s16, 0xFB00), BKD_J1939_INDICATOR);
	assert_int_equal(dbc_j1939_range(&s16, 0xFDFF), BKD_J1939_INDICATOR);
	assert_int_equal(dbc_j1939_range(&s16, 0xFE00), BKD_J1939_ERROR);
	assert_int_equal(dbc_j1939_range(&s16, 0xFEFF), BKD_J1939_ERROR);
	assert_int_equal(dbc_j1939_range(&s16, 0xFF00), BKD_J1939_NOT_AVAILABLE);
	assert_int_equal(dbc_j1939_range(&s32, 0xFAFFFFFF), BKD_J1939_VALID);
	assert_int_equal(dbc_j1939_range(&s32, 0xFE000000), BKD_J1939_ERROR);
	assert_int_equal(dbc_j1939_range(&s32, 0xFFFFFFFF), BKD_J1939_NOT_AVAILABLE);
	assert_int_equal(dbc_j1939_range(&s2, 1), BKD_J1939_VALID);
	assert_int_equal(dbc_j1939_range(&s2, 2), BKD_J1939_ERROR);
	assert_int_equal(dbc_j1939_range(&s2, 3), BKD_J1939_NOT_AVAILABLE);
	assert_int_equal(dbc_j1939_range(&s12, 0xFFF), BKD_J1939_VALID);
	assert_int_equal(dbc_j1939_range(&s16s, 0xFFFF), BKD_J1939_VALID);
	assert_true(dbc_j1939_fault(&s16, 0xFE01));
	assert_false(dbc_j1939_fault(&s16, 0x1234));
}

static struct bkd_frame frame(uint32_t id, bool extended)
{
	struct bkd_frame f;

	memset(&f, 0, sizeof(f));
	f.id = id;
	f.extended = extended;
	f.len = 8;
	return f;
}

static void test_matching(void **state)
{
	struct bkd_dbc_message pdu2 = { .id = 0x18FF0102, .extended = true };
	struct bkd_dbc_message pdu1 = { .id = 0x18EF3302, .extended = true };
	struct bkd_dbc_message std = { .id = 0x181, .extended = false };
	struct bkd_frame f;

	(void)state;
	assert_int_equal(dbc_j1939_pgn(0x18FF0102), 0xFF01);
	assert_int_equal(dbc_j1939_pgn(0x18EF3302), 0xEF00);   /* PS is the DA */
	assert_int_equal(dbc_j1939_pgn(0x1BFF0102), 0x3FF01);  /* EDP and DP */
	assert_int_equal(dbc_j1939_sa(0x18FF0102), 0x02);

	f = frame(0x18FF0102, true);
	assert_true(dbc_frame_matches(&pdu2, BKD_DBC_MATCH_ID, &f));
	f = frame(0x0CFF0102, true);                            /* priority 3 */
	assert_false(dbc_frame_matches(&pdu2, BKD_DBC_MATCH_ID, &f));
	assert_true(dbc_frame_matches(&pdu2, BKD_DBC_MATCH_PGN_SA, &f));
	f = frame(0x18FF0103, true);                            /* another SA */
	assert_false(dbc_frame_matches(&pdu2, BKD_DBC_MATCH_PGN_SA, &f));
	f = frame(0x18FF0202, true);                            /* another PGN */
	assert_false(dbc_frame_matches(&pdu2, BKD_DBC_MATCH_PGN_SA, &f));
	/* pgn: any source address (a sensor that claimed another) */
	f = frame(0x0CFF0187, true);
	assert_true(dbc_frame_matches(&pdu2, BKD_DBC_MATCH_PGN, &f));
	assert_false(dbc_frame_matches(&pdu2, BKD_DBC_MATCH_PGN_SA, &f));
	f = frame(0x18FF0287, true);                            /* another PGN */
	assert_false(dbc_frame_matches(&pdu2, BKD_DBC_MATCH_PGN, &f));
	f = frame(0x1CEFFF02, true);                            /* PDU1, global DA */
	assert_true(dbc_frame_matches(&pdu1, BKD_DBC_MATCH_PGN_SA, &f));
	assert_false(dbc_frame_matches(&pdu1, BKD_DBC_MATCH_ID, &f));

	f = frame(0x181, false);
	assert_true(dbc_frame_matches(&std, BKD_DBC_MATCH_ID, &f));
	assert_true(dbc_frame_matches(&std, BKD_DBC_MATCH_PGN_SA, &f));
	f = frame(0x181, true);                                 /* 29-bit 0x181 */
	assert_false(dbc_frame_matches(&std, BKD_DBC_MATCH_ID, &f));
	f = frame(0x181, false);
	f.rtr = true;
	assert_false(dbc_frame_matches(&std, BKD_DBC_MATCH_ID, &f));
	f.rtr = false;
	f.error = true;
	assert_false(dbc_frame_matches(&std, BKD_DBC_MATCH_ID, &f));
}

static void test_units(void **state)
{
	(void)state;
	assert_true(dbc_unit_metres("m") == 1.0);
	assert_true(dbc_unit_metres("mm") == 0.001);
	assert_true(dbc_unit_metres("um") == 1e-6);
	assert_true(dbc_unit_metres("\xc2\xb5m") == 1e-6);
	assert_true(dbc_unit_metres("cm") == 0.01);
	assert_true(dbc_unit_metres("") == 0);
	assert_true(dbc_unit_metres("deg") == 0);
	assert_true(dbc_unit_metres("MM") == 0);
}

static void test_sensor_files(void **state)
{
	const char *files[] = { "dbc/sensors/temposonics-mh-j1939.dbc",
				"dbc/sensors/temposonics-e-canopen.dbc", "dbc/bucketd.dbc" };
	char err[256];

	(void)state;
	for (size_t i = 0; i < sizeof(files) / sizeof(files[0]); i++) {
		if (dbc_load(files[i], &db, err, sizeof(err)) != 0)
			fail_msg("%s", err);
		assert_true(db.n_msg > 0);
	}
	assert_int_equal(dbc_load("no/such.dbc", &db, err, sizeof(err)), -1);
	assert_string_equal(err, "no/such.dbc: No such file or directory");
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_good_file),
		cmocka_unit_test(test_crlf_and_bom),
		cmocka_unit_test(test_find_errors),
		cmocka_unit_test(test_refusals),
		cmocka_unit_test(test_every_problem_reported),
		cmocka_unit_test(test_unmappable_kept),
		cmocka_unit_test(test_real_world_features),
		cmocka_unit_test(test_large_database),
		cmocka_unit_test(test_independent_signals_dropped),
		cmocka_unit_test(test_long_strings),
		cmocka_unit_test(test_extraction),
		cmocka_unit_test(test_short_frames),
		cmocka_unit_test(test_j1939_ranges),
		cmocka_unit_test(test_matching),
		cmocka_unit_test(test_units),
		cmocka_unit_test(test_sensor_files),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
