/* SPDX-License-Identifier: MIT */
/*
 * j1939.h - bucketd as a J1939 citizen: the 64-bit NAME, identifiers,
 * address claiming (J1939-81), requests (J1939-21), the BAM transport and
 * diagnostics (DM1, DM2, software and ECU identification; J1939-73/-71).
 *
 * Pure: no I/O, no allocation, no globals, no clock. Time is uint64_t
 * microseconds given by the caller (frame stamps and tick times), so a
 * replay of a candump log produces the same frames at the same times as
 * the live run did. Frames to send come back in caller-provided fixed
 * arrays, to be sent (and, in replay, stamped) at the time of the call.
 * docs/j1939.md describes the procedures and how the engine drives them.
 */
#ifndef BUCKETD_J1939_H
#define BUCKETD_J1939_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "bucketd/can_frame.h"

/* ------------------------------------------------------------ addresses */

#define J1939_ADDR_MAX 253u    /* highest address a CA may claim */
#define J1939_ADDR_NULL 254u   /* "no address": Cannot Claim is sent from it */
#define J1939_ADDR_GLOBAL 255u /* destination: everyone */
/* The self-configurable addresses (J1939-81), the usual fallback range. */
#define J1939_ADDR_SELFCFG_LO 128u
#define J1939_ADDR_SELFCFG_HI 247u

/* PGNs used here. */
#define J1939_PGN_ACK 59392u           /* 0xE800 Acknowledgement */
#define J1939_PGN_REQUEST 59904u       /* 0xEA00 Request */
#define J1939_PGN_TP_DT 60160u         /* 0xEB00 TP.DT */
#define J1939_PGN_TP_CM 60416u         /* 0xEC00 TP.CM */
#define J1939_PGN_ADDRESS_CLAIM 60928u /* 0xEE00 Address Claimed / Cannot Claim */
#define J1939_PGN_ECU_ID 64965u        /* 0xFDC5 ECU identification */
#define J1939_PGN_DM1 65226u           /* 0xFECA active DTCs */
#define J1939_PGN_DM2 65227u           /* 0xFECB previously active DTCs */
#define J1939_PGN_SOFT_ID 65242u       /* 0xFEDA software identification */

#define J1939_PRIO_DEFAULT 6u /* requests, claims, DM1/DM2, identification */
#define J1939_PRIO_TP 7u      /* transport protocol frames */

/* ------------------------------------------------------------ NAME */

/* The NAME's fields (J1939-81), most significant first: a lower numeric
 * NAME has the higher priority in address arbitration. */
struct j1939_name {
	bool arbitrary_address; /* bit 63: may claim any address of a range */
	uint8_t industry_group; /* bits 62-60 */
	uint8_t vehicle_system_instance; /* bits 59-56 */
	uint8_t vehicle_system; /* bits 55-49 */
	bool reserved;          /* bit 48 */
	uint8_t function;       /* bits 47-40 */
	uint8_t function_instance; /* bits 39-35 */
	uint8_t ecu_instance;   /* bits 34-32 */
	uint16_t manufacturer;  /* bits 31-21 */
	uint32_t identity;      /* bits 20-0 */
};

/* bucketd's default NAME, 0xB0008A0000000000: arbitrary address capable,
 * industry group 3 (construction equipment), vehicle system 0
 * (non-specific) and its instance 0, function 138 (industry group 3's
 * "supplemental sensor processing unit": bucketd turns cylinder sensor
 * readings into bucket positions), function and ECU instance 0,
 * manufacturer code 0 and identity number 0. An integrator sets the
 * SAE-assigned manufacturer code and an identity number unique on the
 * machine (docs/j1939.md, "NAME"); bucketd --check-config says when the
 * NAME is this default. */
#define J1939_DEFAULT_ARBITRARY true
#define J1939_DEFAULT_INDUSTRY_GROUP 3u
#define J1939_DEFAULT_FUNCTION 138u
#define J1939_DEFAULT_MANUFACTURER 0u
#define J1939_DEFAULT_IDENTITY 0u

/* Packs fields into the 64-bit NAME; out-of-width values are masked to
 * their field. */
uint64_t j1939_name_pack(const struct j1939_name *n);
void j1939_name_unpack(uint64_t name, struct j1939_name *n);
/* The default NAME above. */
uint64_t j1939_name_default(void);
/* <0: a has the higher priority (lower NAME), 0: equal, >0: b wins. */
int j1939_name_cmp(uint64_t a, uint64_t b);
/* The NAME as the 8 data bytes of an address claim (little-endian). */
void j1939_name_to_bytes(uint64_t name, uint8_t out[8]);
uint64_t j1939_name_from_bytes(const uint8_t in[8]);

/* ------------------------------------------------------------ identifiers */

/* A 29-bit identifier's parts. pgn is the 18-bit PGN (EDP, DP, PF, PS)
 * with PS = 0 for PDU1 (PF < 240), where da is the destination; PDU2
 * (PF >= 240) has PS in the PGN and da = J1939_ADDR_GLOBAL. */
struct j1939_id {
	uint8_t priority; /* 0..7 */
	uint32_t pgn;
	uint8_t da;
	uint8_t sa;
};

bool j1939_pgn_is_pdu1(uint32_t pgn);
/* Packs the parts (fields masked to their widths; da ignored for PDU2). */
uint32_t j1939_id_pack(const struct j1939_id *id);
void j1939_id_unpack(uint32_t id, struct j1939_id *out);

/* ------------------------------------------------------------ requests */

/* A parsed Request (PGN 59904). */
struct j1939_request {
	uint32_t pgn;      /* the requested PGN */
	uint8_t requester; /* its source address (J1939_ADDR_NULL allowed) */
	bool global;       /* sent to J1939_ADDR_GLOBAL */
	bool to_us;        /* global, or to our_sa */
};

/* True when f is a Request (extended, PGN 59904, at least 3 data bytes;
 * J1939-21 sends 3); fills r. our_sa = J1939_ADDR_NULL matches global
 * requests only. */
bool j1939_request_parse(const struct bkd_frame *f, uint8_t our_sa,
			 struct j1939_request *r);
/* A Request for pgn from sa to da (priority 6, 3 data bytes). */
void j1939_request_frame(uint32_t pgn, uint8_t sa, uint8_t da, struct bkd_frame *f);
/* The NACK (Acknowledgement, control byte 1) that J1939-21 asks for when
 * a request sent to us alone names a PGN we do not send: to global,
 * data[1..3] 0xFF, the requester's address in data[4] and the PGN in
 * data[5..7]. */
void j1939_nack_frame(uint32_t pgn, uint8_t requester, uint8_t sa, struct bkd_frame *f);

/* ------------------------------------------------------------ address claim */

/* Claims last this long before other traffic may follow, for addresses
 * 128-247 (J1939-81: contenders have 250 ms to answer); addresses 0-127
 * and 248-253 may send at once. */
#define J1939_AC_WAIT_US 250000u
/* A Cannot Claim answering a request, and a new claim after Cannot Claim
 * once an address frees, wait a pseudo-random 0..153 ms (J1939-81), here
 * 0.6 ms times a byte derived from the NAME, so that several CAs without
 * an address do not collide, and replay repeats it. */
#define J1939_AC_CC_STEP_US 600u
/* Frames one tick may return: the claim owed, or a Cannot Claim. */
#define J1939_AC_OUT_MAX 1
/* Slots of the table from a claiming NAME to its address: twice the
 * addresses, so that a lookup probes a few slots whatever the claims. */
#define J1939_AC_SLOT_BITS 9u
#define J1939_AC_SLOTS (1u << J1939_AC_SLOT_BITS)

/*
 * The claim procedure decides on frames and sends on ticks: a frame that
 * calls for our claim (a request, a contender to defend against, a lost
 * address) makes one claim owed, and the next j1939_ac_on_tick() sends it.
 * So a burst of requests between two ticks gets one answer, the claim is
 * stamped with the tick time like every other output in replay, and the
 * 250 ms wait of a new claim counts from the tick that sent it.
 */
enum j1939_ac_state {
	J1939_AC_START,        /* nothing sent yet: the next tick claims */
	J1939_AC_CLAIMING,     /* claim owed or sent, its wait not over */
	J1939_AC_HELD,         /* the address is ours: may_send */
	J1939_AC_CANNOT_CLAIM, /* lost, no free address: silent but for claims,
				* claims again when an address it may take frees */
};

/* What a call changed (for the log and systemd STATUS=). */
enum j1939_ac_event {
	J1939_AC_EV_NONE,
	J1939_AC_EV_CLAIM,        /* tick: sent a new claim for .address (start, move, reset) */
	J1939_AC_EV_HELD,         /* tick: the wait passed, .address is ours */
	J1939_AC_EV_DEFENDED,     /* frame: .rival claimed our address; our claim is owed */
	J1939_AC_EV_MOVED,        /* frame: lost .lost_address to .rival, will claim .address */
	J1939_AC_EV_CANNOT_CLAIM, /* frame: lost .lost_address to .rival, nothing free */
};
#define J1939_AC_EV_COUNT (J1939_AC_EV_CANNOT_CLAIM + 1)

struct j1939_ac_note {
	enum j1939_ac_event event; /* the last change of the call */
	uint64_t rival;            /* the NAME that caused it */
	uint8_t lost_address;
	uint8_t address;           /* j1939_ac_address() after the call */
};

struct j1939_ac {
	uint64_t name;
	uint8_t preferred;
	uint8_t range_lo, range_hi; /* lo > hi: no range */
	enum j1939_ac_state state;
	uint8_t address;          /* claimed or held; J1939_ADDR_NULL otherwise */
	bool owed;                /* the next tick sends our claim (or Cannot Claim) */
	bool new_claim;           /* ... and it starts the wait */
	uint64_t settle_us;       /* CLAIMING, claim sent: HELD from this time */
	bool cc_pending;          /* a Cannot Claim answer is due at cc_due_us */
	uint64_t cc_due_us;
	bool retry_pending;       /* CANNOT_CLAIM: an address freed, claim at retry_us */
	uint64_t retry_us;
	/* Claims seen from others: taken[a] with its NAME in owner[a]; and
	 * by_name, open addressing on the NAME: each taken address once
	 * (J1939_ADDR_GLOBAL: an empty slot), so that a NAME's older
	 * address is found without a scan of every address. */
	bool taken[J1939_ADDR_MAX + 1];
	uint64_t owner[J1939_ADDR_MAX + 1];
	uint8_t by_name[J1939_AC_SLOTS];
};

/* Starts in J1939_AC_START: the first tick claims preferred. preferred
 * <= 253; range_lo > range_hi means no range, else range_hi <= 253; the
 * range is only used when the NAME is arbitrary address capable. 0, or -1
 * with a message in err. */
int j1939_ac_init(struct j1939_ac *st, uint64_t name, uint8_t preferred,
		  uint8_t range_lo, uint8_t range_hi, char *err, size_t errlen);

/* A received frame (any: the non-J1939 ones are ignored; note may be
 * NULL). Handles a Request for Address Claim to global or to our address
 * (our claim owed, or a delayed Cannot Claim when we have no address), a
 * claim for our address (defend when our NAME is lower, else move to the
 * first free address of the range or Cannot Claim), a claim for another
 * address (noted as taken; the same NAME's older address is freed), a
 * Cannot Claim (frees its NAME's address) and our own NAME's claims
 * (ignored: the log of a live run holds them). The address to move to is
 * the preferred one if we may take it, else the first free address of
 * the range, else the first of the range held by a lower-priority NAME
 * (contested: J1939-81 lets the higher priority take it). After Cannot
 * Claim, a frame that makes such an address available starts a retry
 * after the same NAME-derived delay as a Cannot Claim answer. Sends
 * nothing itself; the cost per frame does not grow with the claims
 * seen. */
void j1939_ac_on_frame(struct j1939_ac *st, uint64_t t_us, const struct bkd_frame *f,
		       struct j1939_ac_note *note);
/* Time passes: a due retry after Cannot Claim picks its address (none
 * left: it stays in Cannot Claim), the owed frame goes out (a new claim
 * starts its wait here), CLAIMING becomes HELD once the wait is over, a
 * due Cannot Claim answer goes out. Returns the number of frames in out (0 or 1), to be
 * sent before any other output of the tick. note may be NULL. */
unsigned j1939_ac_on_tick(struct j1939_ac *st, uint64_t t_us,
			  struct bkd_frame out[J1939_AC_OUT_MAX], struct j1939_ac_note *note);
/* The bus came back (bus-off recovered, interface re-opened): claim again
 * at the next tick, the claimed or held address if any, else (after
 * Cannot Claim, forgetting the claims seen) the preferred one; the wait
 * starts again. */
void j1939_ac_bus_reset(struct j1939_ac *st);

/* The claimed or held address, or J1939_ADDR_NULL (before the first
 * tick, after Cannot Claim). */
uint8_t j1939_ac_address(const struct j1939_ac *st);
/* True when frames other than claims may be sent from
 * j1939_ac_address() at t_us: HELD, or CLAIMING with the claim sent and
 * its wait over. */
bool j1939_ac_may_send(const struct j1939_ac *st, uint64_t t_us);
/* "claiming", "held", ... for the log. */
const char *j1939_ac_state_name(enum j1939_ac_state s);
const char *j1939_ac_event_name(enum j1939_ac_event e);
/* The note as a log line, e.g. "J1939 address 0xB0 lost to NAME
 * 0x...; claiming 0x80" (empty for J1939_AC_EV_NONE); true when it says
 * the address was lost (a warning, not a notice). */
bool j1939_ac_note_text(const struct j1939_ac_note *n, char *buf, size_t len);

/* The Address Claimed frame of name from sa (sa = J1939_ADDR_NULL: Cannot
 * Claim). */
void j1939_claim_frame(uint64_t name, uint8_t sa, struct bkd_frame *f);
/* True when f is an Address Claimed / Cannot Claim frame (extended, PGN
 * 60928, 8 bytes); fills its NAME and source address. */
bool j1939_claim_parse(const struct bkd_frame *f, uint64_t *name, uint8_t *sa);

/* ------------------------------------------------------------ transport (BAM) */

#define J1939_TP_MAX 255u     /* largest message sent here, bytes */
/* Gap between BAM packets: J1939-21 asks for 50 to 200 ms. Each packet
 * is due this long after the previous one went out, so with ticks of
 * period P the gaps are 50 to 50 + P ms. */
#define J1939_TP_GAP_US 50000u
#define J1939_TP_CTRL_BAM 32u

/* One broadcast (BAM) in progress: TP.CM now, then one TP.DT per gap. */
struct j1939_bam {
	bool busy;
	uint32_t pgn;
	uint8_t sa;
	uint8_t data[J1939_TP_MAX];
	uint16_t len;
	uint8_t next_seq;   /* 0: TP.CM next, then 1..packets */
	uint8_t packets;
	uint64_t due_us;
};

/* Starts a BAM of len bytes (9..J1939_TP_MAX) of pgn from sa at t_us;
 * -1 if busy or len out of bounds. */
int j1939_bam_start(struct j1939_bam *b, uint64_t t_us, uint32_t pgn, uint8_t sa,
		    const uint8_t *data, size_t len);
/* The frame due at t_us, if any (true): TP.CM first, then each TP.DT
 * (sequence 1.., 7 data bytes, the last padded with 0xFF). busy ends with
 * the last packet. */
bool j1939_bam_poll(struct j1939_bam *b, uint64_t t_us, struct bkd_frame *f);
/* Abandons a broadcast (the address was lost: it must not go on). */
void j1939_bam_abort(struct j1939_bam *b);

/* A message of len <= 8 bytes as one frame, padded with 0xFF to 8. */
void j1939_single_frame(uint32_t pgn, uint8_t prio, uint8_t sa, uint8_t da,
			const uint8_t *data, size_t len, struct bkd_frame *f);

/* ------------------------------------------------------------ DTCs */

/* Lamp states (2 bits each in DM1/DM2 byte 1) and flash (byte 2). */
#define J1939_LAMP_OFF 0u
#define J1939_LAMP_ON 1u
#define J1939_FLASH_NONE 3u /* "do not flash" / not available */

struct j1939_lamps {
	uint8_t mil, red_stop, amber, protect; /* J1939_LAMP_* */
};

/* A diagnostic trouble code: SPN (19 bits), FMI (5 bits), occurrence
 * count (7 bits, 1..126; 127 = not available). Conversion method 0. */
struct j1939_dtc {
	uint32_t spn;
	uint8_t fmi;
	uint8_t oc;
};

#define J1939_FMI_ERRATIC 2u         /* data erratic, intermittent or incorrect */
#define J1939_FMI_UPDATE_RATE 9u     /* abnormal update rate */
#define J1939_FMI_BAD_DEVICE 12u     /* bad intelligent device or component */
#define J1939_FMI_CALIBRATION 13u    /* out of calibration */
#define J1939_FMI_NETWORK 19u        /* received network data in error */
#define J1939_FMI_CONDITION 31u      /* condition exists */
#define J1939_OC_MAX 126u

/* DM1/DM2 payload: lamps, flash bytes (no flashing), then 4 bytes per
 * code (SPN bits 0-7, 8-15, then SPN bits 16-18 in the top 3 bits over
 * the FMI, then CM = 0 and the count). No code: SPN 0, FMI 0, OC 0; one
 * code or none: padded with 0xFF to 8 bytes. Returns the length (8, or
 * 2 + 4n for n >= 2), 0 when cap is too small. */
size_t j1939_dm_payload(const struct j1939_lamps *lamps, const struct j1939_dtc *codes,
			size_t n, uint8_t *buf, size_t cap);

/* bucketd's faults and their codes (docs/j1939.md has the table). The
 * SPNs are in the manufacturer-specific range 520192-524287: SPN
 * J1939_SPN_SENSOR_BASE + s for sensor s (0 boom, 1 stick, 2 bucket
 * cylinder, 3 swing), J1939_SPN_TRACKER for the tracker. */
#define J1939_SPN_PROPRIETARY_LO 520192u
#define J1939_SPN_PROPRIETARY_HI 524287u
#define J1939_SPN_SENSOR_BASE 520192u
#define J1939_SPN_TRACKER 520200u
#define J1939_SENSORS 4u

enum j1939_fault {
	J1939_FAULT_STALE,          /* sensor s: no accepted sample, FMI 9 */
	J1939_FAULT_OUT_OF_RANGE,   /* sensor s: value outside its range, FMI 2 */
	J1939_FAULT_SENSOR,         /* sensor s: SensorStatus != 0, FMI 12 */
	J1939_FAULT_BAD_FRAME,      /* sensor s: bad DLC, FMI 19 */
	J1939_FAULT_TRACKING_LOST,  /* tracker: no valid estimate, FMI 31 */
	J1939_FAULT_NOT_CALIBRATED, /* tracker: no site calibration, FMI 13 */
	J1939_FAULT_COUNT
};

/* The SPN and FMI of a fault (sensor ignored for tracker faults); false
 * for an invalid fault or sensor. oc is left 0. */
bool j1939_fault_dtc(enum j1939_fault fault, unsigned sensor, struct j1939_dtc *dtc);
/* The lamps that n active codes of the table light: amber while any is
 * active (every fault bucketd reports degrades or stops its outputs, none
 * is a reason to stop the machine), the others off. */
void j1939_lamps_for(size_t n_active, struct j1939_lamps *lamps);

/* ------------------------------------------------------------ diagnostics */

/* Every code bucketd can raise fits. */
#define J1939_DTC_MAX 24u
/* DM1 is sent this often while a code is active. A code's change of
 * state is sent at once, but not more than once per this period for the
 * same code (J1939-73's guard against intermittent faults); a change
 * held back goes out when its period is over. */
#define J1939_DM1_PERIOD_US 1000000u
/* NACKs waiting for their tick (the same request twice is one). */
#define J1939_REQ_QUEUE 8u
/* The PGNs answered: DM1, DM2, software and ECU identification. */
#define J1939_ANSWERED 4u
/* Frames one diagnostics tick may return. */
#define J1939_DIAG_OUT_MAX 4

/* One code's history. */
struct j1939_dtc_rec {
	uint32_t spn;
	uint8_t fmi;
	uint8_t oc;          /* times it became active, up to J1939_OC_MAX */
	bool active;         /* now */
	bool reported;       /* its state as of the last DM1 sent */
	bool ever_reported;
	uint64_t change_sent_us; /* when the last DM1 reporting a change of it went out */
};

/* A set of source addresses (0..255), one bit each. */
struct j1939_addr_set {
	uint32_t bit[8];
};

struct j1939_diag {
	struct j1939_dtc_rec rec[J1939_DTC_MAX]; /* in order of first activation */
	unsigned nrec;
	unsigned dropped;        /* codes that did not fit (never with bucketd's table) */
	bool dm1_sent;           /* a DM1 has gone out: dm1_last_us is valid */
	uint64_t dm1_last_us;
	/* Requests to answer at the next ticks. Every answer goes to
	 * global, so one answer of a PGN serves everyone who asked before
	 * it started: owed[i] with the requesters in askers[i], per PGN of
	 * J1939_ANSWERED; bam_askers are those the BAM in progress answers
	 * (asking again while it runs changes nothing). The NACKs owed are
	 * in req, in order of arrival. */
	bool owed[J1939_ANSWERED];
	struct j1939_addr_set askers[J1939_ANSWERED];
	struct j1939_addr_set bam_askers;
	unsigned bam_next;       /* the owed answer by BAM to try first */
	struct j1939_request req[J1939_REQ_QUEUE];
	unsigned nreq;
	/* Requests never answered: NACKs that found req full, and the
	 * answers owed when the address was lost. */
	uint32_t req_dropped;
	struct j1939_bam bam;
	uint8_t soft_id[J1939_TP_MAX];
	uint16_t soft_id_len;
	uint8_t ecu_id[J1939_TP_MAX];
	uint16_t ecu_id_len;
};

/* ECU identification fields (J1939-71), each sent with a '*' after it. */
struct j1939_ecu_id {
	const char *part_number, *serial_number, *location, *type, *manufacturer;
};

/* Software identification payload (PGN 65242): a byte with the number of
 * fields, then each field followed by '*'. Length, or 0 when a field
 * holds '*' or it does not fit cap. */
size_t j1939_soft_id_payload(const char *const *fields, size_t nfields, uint8_t *buf,
			     size_t cap);
/* ECU identification payload (PGN 64965): the five fields, each followed
 * by '*' (NULL counts as empty). Length, or 0 as above. */
size_t j1939_ecu_id_payload(const struct j1939_ecu_id *id, uint8_t *buf, size_t cap);

/* Builds both identification payloads (up to J1939_TP_MAX bytes each). 0,
 * or -1 with a message in err. */
int j1939_diag_init(struct j1939_diag *d, const char *const *soft_fields, size_t nsoft,
		    const struct j1939_ecu_id *ecu, char *err, size_t errlen);

/* The codes active now (oc ignored), once per tick: a code not active
 * before gets its count raised. Returns true when a code changed state. */
bool j1939_diag_set_active(struct j1939_diag *d, const struct j1939_dtc *active, size_t n);

/* Copies the active (DM1) or previously active (DM2) codes with their
 * counts, up to cap; returns how many there are. */
size_t j1939_diag_active(const struct j1939_diag *d, struct j1939_dtc *out, size_t cap);
size_t j1939_diag_previous(const struct j1939_diag *d, struct j1939_dtc *out, size_t cap);

/* A Request (parsed by j1939_request_parse with our address), answered
 * at the next tick like every other output: DM1, DM2, software or ECU
 * identification (a single frame, or a BAM once the BAM is free; one
 * answer of a PGN serves every requester so far, and a requester whose
 * answer's BAM is in progress is not served twice); a request to us
 * alone for another PGN gets a NACK (J1939_REQ_QUEUE of them wait; more
 * are counted in req_dropped); the address claim PGN is the
 * j1939_ac's, requests not to us are ignored. */
void j1939_diag_on_request(struct j1939_diag *d, const struct j1939_request *r);

/* Per tick, sa our address: the BAM packet due, DM1 when due (every
 * J1939_DM1_PERIOD_US while a code is active; at once on a change, within
 * the per-code limit; a single frame, or a BAM once a DM1 BAM in progress
 * is over), then the answers owed while they fit: the single-frame ones
 * first, then the NACKs, then one BAM start (the answers by BAM taken
 * in turn), so that long answers never hold back short ones. may_send
 * false (the address is not ours): nothing goes out, a BAM in progress
 * is abandoned and the requests owed are dropped and counted (the
 * requester asks again); DM1 stays due. Returns the number of frames in
 * out. */
unsigned j1939_diag_on_tick(struct j1939_diag *d, uint64_t t_us, bool may_send, uint8_t sa,
			    struct bkd_frame out[J1939_DIAG_OUT_MAX]);

/* The clock stepped from from_us (the last tick's time on the old clock)
 * to to_us (engine_clock_step()): every time the claim and the
 * diagnostics hold (the claim's wait, a Cannot Claim's delay, the DM1
 * period and each code's change limit, the BAM gap) keeps its distance
 * from now, so each runs on as if the clock had not moved. */
void j1939_clock_step(struct j1939_ac *ac, struct j1939_diag *d, uint64_t from_us,
		      uint64_t to_us);

#endif
