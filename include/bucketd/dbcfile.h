/* SPDX-License-Identifier: MIT */
/*
 * dbcfile.h - the integrator's DBC file: a parser for the subset of the
 * format that describes where a sensor's values sit in its frames, and the
 * extraction of a signal's value from a frame.
 *
 * Not to be confused with src/bucketd_dbc.[ch], the codec cantools
 * generates for bucketd's own messages at build time: this reads any DBC at
 * run time, in C, because the gateway has no Python.
 *
 * Pure: dbc_parse() works on a string into a caller-owned struct bkd_dbc of
 * fixed-size tables (no allocation, no globals); dbc_load() is the only
 * function that touches the file system. Extraction works on a frame's
 * bytes and allocates nothing.
 *
 * Accepted: LF or CRLF line ends, a leading UTF-8 byte order mark, and
 * the statements
 *   VERSION, NS_, BS_, BU_        read and ignored
 *   BO_ id name: dlc sender       id bit 31 = 29-bit (extended) identifier;
 *                                 dlc 0..8 (classic CAN)
 *    SG_ name : start|length@order sign (factor,offset) [min|max] "unit" rx
 *                                 start 0..63, length 1..64, @1 Intel
 *                                 (little endian), @0 Motorola (big endian,
 *                                 start = the most significant bit in the
 *                                 DBC's sawtooth numbering, as cantools and
 *                                 Vector tools use it), + unsigned, - signed
 *   BA_DEF_, BA_DEF_DEF_, BA_     read; only the database's "ProtocolType"
 *                                 and the messages' "VFrameFormat" are used
 *   CM_, VAL_, VAL_TABLE_, BO_TX_BU_, SIG_GROUP_, EV_, ENVVAR_DATA_,
 *   BA_DEF_REL_, BA_DEF_DEF_REL_, BA_REL_
 *                                 skipped (strings may span lines)
 *   SIG_VALTYPE_ ... : 0 ;        accepted (it says "integer")
 * Refused, with "FILE:LINE: reason": multiplexed signals (M, mN),
 * SG_MUL_VAL_, floating-point signals (SIG_VALTYPE_ 1 or 2), DLC above 8,
 * a signal that does not fit in its message's DLC, duplicate message names
 * or identifiers, duplicate signal names within a message, message,
 * signal or node names or units longer than the tables hold, more
 * messages or signals than the tables hold, any other statement, and
 * anything malformed. Attribute names and string values are only
 * compared, so a long one is clipped, not refused.
 * The messages of "VECTOR__INDEPENDENT_SIG_MSG" (Vector's holder of
 * signals without a message, identifier 0xC0000000) are read and dropped.
 */
#ifndef BUCKETD_DBCFILE_H
#define BUCKETD_DBCFILE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bucketd/can_frame.h"

/* Tables large enough for a whole machine's DBC (struct bkd_dbc is then
 * about 310 KiB: a load-time object, from which a caller keeps the few
 * signals it uses). */
#define BKD_DBC_MAX_MESSAGES 256  /* messages per file */
#define BKD_DBC_MAX_SIGNALS 2048  /* signals per file, all messages together */
#define BKD_DBC_NAME_MAX 64       /* message or signal name, with the NUL */
#define BKD_DBC_UNIT_MAX 32       /* unit string, with the NUL */
#define BKD_DBC_FILE_MAX (1024 * 1024) /* largest file dbc_load() reads */
#define BKD_DBC_EXTENDED_FLAG 0x80000000u /* BO_ id bit: 29-bit identifier */

struct bkd_dbc_signal {
	char name[BKD_DBC_NAME_MAX];
	char unit[BKD_DBC_UNIT_MAX];
	uint16_t message;    /* index of its message in bkd_dbc.msg */
	uint8_t start;       /* DBC start bit, 0..63 */
	uint8_t length;      /* bits, 1..64 */
	bool big_endian;     /* @0 (Motorola); false: @1 (Intel) */
	bool is_signed;      /* '-': two's complement */
	double factor;       /* physical = raw * factor + offset */
	double offset;
	double minimum;      /* [min|max] as written (0|0: none given) */
	double maximum;
	int line;            /* of its SG_ line, for messages */
};

struct bkd_dbc_message {
	char name[BKD_DBC_NAME_MAX];
	uint32_t id;         /* 11- or 29-bit identifier, no flag bits */
	bool extended;       /* 29-bit: bit 31 of the BO_ identifier */
	bool j1939;          /* a J1939 parameter group: a 29-bit id, and
	                      * its own BA_ "VFrameFormat" is J1939PG, or it
	                      * has none and the database's ProtocolType is
	                      * "J1939" or its VFrameFormat default J1939PG */
	uint8_t dlc;         /* bytes, 0..8 */
	uint16_t first_signal; /* its signals: sig[first_signal ..] */
	uint16_t signal_count;
	int line;            /* of its BO_ line */
};

struct bkd_dbc {
	char file[BKD_DBC_NAME_MAX * 2]; /* the name errors carry */
	struct bkd_dbc_message msg[BKD_DBC_MAX_MESSAGES]; /* [0, n_msg) are set */
	struct bkd_dbc_signal sig[BKD_DBC_MAX_SIGNALS];   /* [0, n_sig) are set */
	size_t n_msg;
	size_t n_sig;
	bool protocol_j1939; /* BA_ "ProtocolType" "J1939" (or its default) */
};

/* Parse text (a C string) into db. file names the source in error
 * messages ("FILE:LINE: reason"); NULL means "dbc". Returns 0, or -1 with
 * the reason in err (db is then unusable). */
int dbc_parse(const char *text, const char *file, struct bkd_dbc *db,
	      char *err, size_t errlen);

/* Read path into buf (at most buflen - 1 bytes; a longer file is refused)
 * and parse it. The one function here with I/O. */
int dbc_load(const char *path, char *buf, size_t buflen, struct bkd_dbc *db,
	     char *err, size_t errlen);

/* The signal "MESSAGE.SIGNAL" of db, or NULL with the reason in err
 * ("no message X in FILE", "message X has no signal Y in FILE", "not
 * MESSAGE.SIGNAL"). */
const struct bkd_dbc_signal *dbc_find(const struct bkd_dbc *db, const char *ref,
				      char *err, size_t errlen);

/* The message a signal belongs to. */
const struct bkd_dbc_message *dbc_signal_message(const struct bkd_dbc *db,
						 const struct bkd_dbc_signal *s);

/* The first other signal of s's message that shares a bit of the frame
 * with s (and can be in the same frame as s), or NULL. */
const struct bkd_dbc_signal *dbc_overlap(const struct bkd_dbc *db, const struct bkd_dbc_signal *s);

/* ---------------------------------------------------------- extraction */

/* The functions below read only the signal or message they are given,
 * never the database: copies of a struct bkd_dbc_signal and its
 * struct bkd_dbc_message work after the struct bkd_dbc is gone. */

/* Bytes 0..n-1 of a frame that s needs (its highest byte + 1). */
unsigned dbc_signal_bytes(const struct bkd_dbc_signal *s);

/* The raw bits of s in data[0..len-1], right-aligned (bit 0 = the
 * signal's least significant bit), not sign-extended. false if len is
 * shorter than dbc_signal_bytes(s) (raw is then 0). */
bool dbc_raw(const struct bkd_dbc_signal *s, const uint8_t *data, size_t len, uint64_t *raw);

/* raw as a two's complement number of s->length bits if s is signed, as
 * an unsigned one otherwise, converted to double (correctly rounded above
 * 2^53), times factor plus offset, in double arithmetic without fused
 * multiply-add: the value cantools computes in Python's floats. */
double dbc_physical(const struct bkd_dbc_signal *s, uint64_t raw);

/* The raw bits (as dbc_raw() gives them) whose dbc_physical() is phys,
 * within a millionth of a step (a decimal value such as 0.3 is no exact
 * multiple of a binary factor such as 0.1); false if no raw value of s
 * is. */
bool dbc_raw_of(const struct bkd_dbc_signal *s, double phys, uint64_t *raw);

/* raw sign-extended from s->length bits (s signed) or as is (unsigned;
 * then values above INT64_MAX wrap, use raw itself). */
int64_t dbc_raw_signed(const struct bkd_dbc_signal *s, uint64_t raw);

/*
 * SAE J1939-71's ranges for a transmitted parameter, by its size: of the
 * raw values of a 1-, 2- or 4-byte parameter (8, 16, 32 bits) the top of
 * the range is not a measurement:
 *            valid          indicator        error            not available
 *   8 bit    0x00-0xFA      0xFB-0xFD        0xFE             0xFF
 *   16 bit   0-0xFAFF       0xFB00-0xFDFF    0xFE00-0xFEFF    0xFF00-0xFFFF
 *   32 bit   0-0xFAFFFFFF   0xFB..-0xFD..    0xFE000000-..    0xFF000000-..
 * and of a 2-bit discrete parameter 00/01 are states, 10 error, 11 not
 * available. Other lengths have no such convention (always VALID), nor
 * have signed signals (J1939 parameters are unsigned with an offset; a
 * two's complement signal's top bit patterns are ordinary negative
 * values). The "indicator" range is J1939-71's "parameter specific
 * indicator" block: not a reading either.
 */
enum bkd_j1939_range {
	BKD_J1939_VALID = 0,
	BKD_J1939_INDICATOR,
	BKD_J1939_ERROR,
	BKD_J1939_NOT_AVAILABLE,
};

enum bkd_j1939_range dbc_j1939_range(const struct bkd_dbc_signal *s, uint64_t raw);

/* Not a reading: dbc_j1939_range() is anything but VALID. A sensor fault
 * when the signal's message is a J1939 one (bkd_dbc_message.j1939). */
bool dbc_j1939_fault(const struct bkd_dbc_signal *s, uint64_t raw);

/* ------------------------------------------------------------ matching */

/* How an input's frames are recognised. */
enum bkd_dbc_match {
	BKD_DBC_MATCH_ID = 0,   /* the exact identifier and frame format */
	BKD_DBC_MATCH_PGN_SA,   /* 29-bit only: same J1939 PGN and source
	                         * address, priority (and, for PDU1, the
	                         * destination address) ignored */
	BKD_DBC_MATCH_PGN,      /* 29-bit only: same J1939 PGN from any source
	                         * address: a sensor that claims its address
	                         * dynamically (the only sender of the PGN) */
};

/* J1939 fields of a 29-bit identifier (J1939-21): priority bits 26-28,
 * EDP 25, DP 24, PF 16-23, PS 8-15, SA 0-7. The PGN is EDP|DP|PF|PS, with
 * PS zeroed when PF < 240 (PDU1: PS is a destination address). */
uint32_t dbc_j1939_pgn(uint32_t id);
uint8_t dbc_j1939_sa(uint32_t id);

/* Whether f is a frame of message m under rule how: a data frame (not
 * error, not remote) whose identifier matches. BKD_DBC_MATCH_PGN_SA on
 * a message with an 11-bit identifier is the exact match, and so is
 * BKD_DBC_MATCH_PGN. The frame's
 * length is not checked here: dbc_raw() refuses a frame too short for a
 * signal. */
bool dbc_frame_matches(const struct bkd_dbc_message *m, enum bkd_dbc_match how,
		       const struct bkd_frame *f);

/* The metres one unit of a length unit is: "m" 1, "cm" 0.01, "mm" 0.001,
 * "um" / "µm" (UTF-8) / "micron" 1e-6; 0 for any other unit (the
 * caller then needs an explicit scale). */
double dbc_unit_metres(const char *unit);

#endif
