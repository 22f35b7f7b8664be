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
 * dbc_parse() works on a string, without I/O or globals; it allocates
 * the tables of the struct bkd_dbc it fills (sized from the text),
 * which dbc_free() releases: a load-time object, from which a caller
 * copies the few signals it maps and then frees. dbc_load() is the only
 * function that touches the file system. Extraction works on a frame's
 * bytes and allocates nothing.
 *
 * Every file cantools loads (strict=False) is read: LF, CRLF or CR line
 * ends, `//` comments, a leading UTF-8 byte order mark, UTF-8 or (a file
 * that is not valid UTF-8) latin-1 text, whose units are kept as UTF-8;
 * the statements
 *   VERSION, NS_, BS_, BU_        read and ignored (BU_ may span lines)
 *   BO_ id name: length sender    id bit 31 = 29-bit (extended) identifier;
 *                                 any length (longer than 8 bytes: a J1939
 *                                 transport group or a CAN FD frame)
 *    SG_ name [M|mN|mNM] : start|length@order sign (factor,offset)
 *        [min|max] "unit" rx      @1 Intel (little endian), @0 Motorola
 *                                 (big endian, start = the most significant
 *                                 bit in the DBC's sawtooth numbering, as
 *                                 cantools and Vector tools use it), +
 *                                 unsigned, - signed; M the multiplexor,
 *                                 mN a signal sent when it is N
 *   BA_DEF_, BA_DEF_DEF_, BA_     "ProtocolType", "VFrameFormat" (ENUM or
 *                                 INT), "SystemMessageLongSymbol" and
 *                                 "SystemSignalLongSymbol" (the name
 *                                 cantools shows replaces the short one)
 *   SIG_VALTYPE_ id signal : t ;  0 integer, 1 IEEE float, 2 IEEE double
 *   SG_MUL_VAL_                   marks extended multiplexing
 *   CM_, VAL_, VAL_TABLE_, BO_TX_BU_, SIG_GROUP_, EV_, ENVVAR_DATA_, the
 *   *_REL_, *SGTYPE*, CAT*, FILTER, NS_DESC_ statements: skipped
 * What bucketd cannot use is kept, with the reason in the message's or
 * the signal's problems (enum bkd_dbc_problem): dbc_mappable() refuses it
 * when a mapping names it, and only then. The file itself is refused
 * only for what cantools refuses too: a malformed statement, a
 * statement without its ';' (the error names the statement's own line,
 * not the one where a later ';' would have ended it), an unknown
 * keyword. Every such problem is reported ("FILE:LINE: reason; ..."), not
 * only the first.
 * The messages of "VECTOR__INDEPENDENT_SIG_MSG" (Vector's holder of
 * signals without a message, identifier 0xC0000000) are read and dropped.
 */
#ifndef BUCKETD_DBCFILE_H
#define BUCKETD_DBCFILE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bucketd/can_frame.h"

#define BKD_DBC_NAME_MAX 128      /* message or signal name, with the NUL */
#define BKD_DBC_UNIT_MAX 64       /* unit string (UTF-8), with the NUL */
#define BKD_DBC_FILE_MAX (64 * 1024 * 1024) /* largest file dbc_load() reads */
#define BKD_DBC_EXTENDED_FLAG 0x80000000u /* BO_ id bit: 29-bit identifier */
#define BKD_DBC_FRAME_MAX 8       /* bytes of the frames bucketd reads */

/* Why a message or signal cannot be mapped (bits of .problems). */
enum bkd_dbc_problem {
	BKD_DBC_P_NOT_IN_FRAME = 1u << 0, /* signal: beyond its message's length */
	BKD_DBC_P_DUP_SIGNAL = 1u << 1,   /* signal: its name twice in the message */
	BKD_DBC_P_NAME = 1u << 2,         /* name longer than the table holds (clipped) */
	BKD_DBC_P_UNIT = 1u << 3,         /* unit longer than the table holds (clipped) */
	BKD_DBC_P_FLOAT_LENGTH = 1u << 4, /* SIG_VALTYPE_ 1 not 32 bits, or 2 not 64 */
	BKD_DBC_P_EXT_MUX = 1u << 5,      /* signal: extended multiplexing (mNM, SG_MUL_VAL_) */
	BKD_DBC_P_NO_MUX = 1u << 6,       /* signal: mN without a multiplexor, or m without N */
	BKD_DBC_P_LENGTH = 1u << 7,       /* signal: longer than 64 bits */
	BKD_DBC_P_LONG_FRAME = 1u << 8,   /* message: longer than 8 bytes */
	BKD_DBC_P_DUP_MESSAGE = 1u << 9,  /* message: its name twice in the file */
	BKD_DBC_P_DUP_ID = 1u << 10,      /* message: its identifier twice in the file */
	BKD_DBC_P_MUXES = 1u << 11,       /* message: more than one multiplexor */
	BKD_DBC_P_BAD_ID = 1u << 12,      /* message: neither 11-bit nor flagged 29-bit */
};

enum bkd_dbc_mux {
	BKD_DBC_PLAIN = 0,      /* in every frame of its message */
	BKD_DBC_MULTIPLEXOR,    /* M: says which multiplexed signals a frame has */
	BKD_DBC_MULTIPLEXED,    /* mN: in the frames whose multiplexor is N */
};

enum bkd_dbc_value_type {
	BKD_DBC_INTEGER = 0,    /* SIG_VALTYPE_ 0, or none */
	BKD_DBC_FLOAT32 = 1,    /* IEEE 754 single: the 32 raw bits */
	BKD_DBC_FLOAT64 = 2,    /* IEEE 754 double: the 64 raw bits */
};

struct bkd_dbc_signal {
	char name[BKD_DBC_NAME_MAX]; /* its long name, if it has one */
	char unit[BKD_DBC_UNIT_MAX];
	uint32_t message;    /* index of its message in bkd_dbc.msg */
	uint16_t start;      /* DBC start bit */
	uint16_t length;     /* bits, >= 1 (mappable: 1..64) */
	bool big_endian;     /* @0 (Motorola); false: @1 (Intel) */
	bool is_signed;      /* '-': two's complement */
	uint8_t value_type;  /* enum bkd_dbc_value_type */
	uint8_t mux;         /* enum bkd_dbc_mux */
	uint32_t mux_value;  /* the N of mN */
	uint32_t problems;   /* enum bkd_dbc_problem bits */
	double factor;       /* physical = raw * factor + offset */
	double offset;
	double minimum;      /* [min|max] as written (0|0: none given) */
	double maximum;
	int line;            /* of its SG_ line, for messages */
	size_t long_name_at; /* while parsing: 1 + offset of its long name's string */
};

struct bkd_dbc_message {
	char name[BKD_DBC_NAME_MAX]; /* its long name, if it has one */
	uint32_t id;         /* 11- or 29-bit identifier, no flag bits */
	bool extended;       /* 29-bit: bit 31 of the BO_ identifier */
	bool j1939;          /* a J1939 parameter group: a 29-bit id, and
	                      * its own BA_ "VFrameFormat" is J1939PG, or it
	                      * has none and the database's ProtocolType is
	                      * "J1939" or its VFrameFormat default J1939PG */
	uint32_t dlc;        /* bytes (mappable: 0..8) */
	uint32_t first_signal; /* its signals: sig[first_signal ..] */
	uint32_t signal_count;
	uint32_t problems;   /* enum bkd_dbc_problem bits */
	int line;            /* of its BO_ line */
	int vff;             /* while parsing: its BA_ "VFrameFormat" */
};

struct bkd_dbc {
	char file[256];                /* the name errors carry */
	struct bkd_dbc_message *msg;   /* [0, n_msg) are set */
	struct bkd_dbc_signal *sig;    /* [0, n_sig) are set */
	size_t n_msg, cap_msg;
	size_t n_sig, cap_sig;
	bool protocol_j1939; /* BA_ "ProtocolType" "J1939" (or its default) */
};

/* Parse text (a C string) into db, which must be zeroed or hold an
 * earlier parse (its tables are reused or freed). file names the source
 * in error messages ("FILE:LINE: reason"); NULL means "dbc". Returns 0,
 * or -1 with every problem found in err ("; " between them; db is then
 * unusable, but still to be dbc_free()d). */
int dbc_parse(const char *text, const char *file, struct bkd_dbc *db,
	      char *err, size_t errlen);

/* Release db's tables (db is then empty and may be parsed into again). */
void dbc_free(struct bkd_dbc *db);

/* Read path (at most BKD_DBC_FILE_MAX bytes) and parse it; the text is
 * freed before it returns. The one function here with I/O. */
int dbc_load(const char *path, struct bkd_dbc *db, char *err, size_t errlen);

/* The signal "MESSAGE.SIGNAL" of db, or NULL with the reason in err
 * ("no message X in FILE", "message X has no signal Y in FILE", "not
 * MESSAGE.SIGNAL"). */
const struct bkd_dbc_signal *dbc_find(const struct bkd_dbc *db, const char *ref,
				      char *err, size_t errlen);

/* The message a signal belongs to. */
const struct bkd_dbc_message *dbc_signal_message(const struct bkd_dbc *db,
						 const struct bkd_dbc_signal *s);

/* The multiplexor (M) of message m, or NULL (none, or more than one). */
const struct bkd_dbc_signal *dbc_multiplexor(const struct bkd_dbc *db,
					     const struct bkd_dbc_message *m);

/* Whether s can be mapped: 0, or -1 with every reason in why, each as
 * "FILE:LINE: MESSAGE.SIGNAL: what is wrong: what to do". */
int dbc_mappable(const struct bkd_dbc *db, const struct bkd_dbc_signal *s, char *why,
		 size_t whylen);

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
 * 2^53), or for a float signal the IEEE number its bits are, times
 * factor plus offset, in double arithmetic without fused multiply-add:
 * the value cantools computes in Python's floats. */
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
 * values), nor float signals. The "indicator" range is J1939-71's
 * "parameter specific indicator" block: not a reading either.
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

/* Whether f, a frame of s's message, carries s: always for a plain
 * signal or the multiplexor; for a multiplexed one, when the multiplexor
 * mux (dbc_multiplexor(), copied) reads s->mux_value. */
bool dbc_frame_has(const struct bkd_dbc_signal *s, const struct bkd_dbc_signal *mux,
		   const struct bkd_frame *f);

/* Whether f is a frame of message m under rule how: a data frame (not
 * error, not remote) whose identifier matches. BKD_DBC_MATCH_PGN_SA on
 * a message with an 11-bit identifier is the exact match, and so is
 * BKD_DBC_MATCH_PGN. The frame's
 * length is not checked here: dbc_raw() refuses a frame too short for a
 * signal. */
bool dbc_frame_matches(const struct bkd_dbc_message *m, enum bkd_dbc_match how,
		       const struct bkd_frame *f);

/* The metres one unit of a length unit is: "m" 1, "cm" 0.01, "mm" 0.001,
 * "um" / "µm" (UTF-8, micro sign or Greek mu) / "micron" 1e-6; 0 for any other unit (the
 * caller then needs an explicit scale). */
double dbc_unit_metres(const char *unit);

#endif
