/* SPDX-License-Identifier: MIT */
/*
 * engine_j1939.c - the engine's J1939 wiring (docs/j1939.md), the part
 * off the frame and tick paths (those are inline in engine_j1939.h): the
 * address claim and the diagnostics set up from the configuration, the
 * claim's notes taken by the shell, and the trouble codes active at a
 * tick from the samples and the tracking. The procedures themselves are
 * j1939.c's.
 *
 * Pure, as the engine: the notes and the faults depend only on the
 * frames' time stamps and the tick times.
 */
#include <stdio.h>

#include "bucketd/engine.h"
#include "bucketd/j1939.h"
#include "engine_impl.h"
#include "engine_j1939.h"

/* The address claim and the diagnostics of e->cfg: the NAME, the
 * preferred address and the range; the software identification
 * (BKD_SOFTWARE_ID, the version) and the ECU identification (serial
 * number: the NAME in hex; location: the machine's name; type:
 * BKD_SOFTWARE_ID). */
int engine_j1939_init(struct bkd_engine *e, char *err, size_t errlen)
{
	const struct bkd_config *cfg = &e->cfg;
	const char *soft[] = { BKD_SOFTWARE_ID, cfg->software_version };
	char serial[2 * sizeof(uint64_t) + 1];
	struct j1939_ecu_id ecu = { .serial_number = serial, .location = cfg->name,
				    .type = BKD_SOFTWARE_ID };
	const struct bkd_addr_range *r = &cfg->address_range;

	snprintf(serial, sizeof(serial), "%016llX", (unsigned long long)cfg->j1939_name);
	if (j1939_ac_init(&e->ac, cfg->j1939_name, cfg->source_address, r->set ? r->lo : 1,
			  r->set ? r->hi : 0, err, errlen))
		return -1;
	return j1939_diag_init(&e->diag, soft, cfg->software_version[0] ? 2 : 1, &ecu, err,
			       errlen);
}

void engine_flush_j1939_notes(struct bkd_engine *e)
{
	engine_flush_notes(e, 0, true);
}

void engine_bus_reset(struct bkd_engine *e)
{
	j1939_ac_bus_reset(&e->ac);
}

bool engine_take_j1939_note(struct bkd_engine *e, struct bkd_j1939_note *out)
{
	struct bkd_note_slot *first = NULL;

	if (!e->notes_due)
		return false;
	for (unsigned i = 0; i < J1939_AC_EV_COUNT; i++) {
		struct bkd_note_slot *s = &e->notes[i];

		if (s->due && (!first || s->out.t_us < first->out.t_us))
			first = s;
	}
	if (!first) {
		e->notes_due = false;
		return false;
	}
	*out = first->out;
	first->due = false;
	return true;
}

const struct j1939_ac *engine_j1939_ac(const struct bkd_engine *e)
{
	return &e->ac;
}

/* Whether sensor s (the cylinders, then the swing) is stale for its
 * trouble code: no accepted sample for stale_after. A cylinder never
 * heard counts once stale_after has passed since the first tick (or the
 * last clock step); the swing only once it has been heard (a machine may
 * have none). */
static bool dtc_stale(const struct bkd_engine *e, unsigned s, uint64_t t)
{
	const struct bkd_sample *x = s < BKD_CYL_COUNT ? &e->cyl[s] : &e->swing;

	if (x->seen)
		return is_stale(e, x, t);
	return s < BKD_CYL_COUNT && t > e->first_tick_us && t - e->first_tick_us > e->stale_us;
}

/* The faults active at t (docs/j1939.md, "Trouble codes") as a mask, bit
 * DTC_BIT(sensor, fault): per sensor (the cylinders, then the swing)
 * stale, out of range, sensor fault, bad length; tracking lost (the
 * tracker has no valid estimate while every cylinder is fresh) and not
 * calibrated on sensor 0's row. */
#define DTC_BIT(s, f) (1u << ((s) * J1939_FAULT_COUNT + (f)))
_Static_assert(J1939_SENSORS * J1939_FAULT_COUNT <= 32, "the fault mask fits 32 bits");
_Static_assert(J1939_SENSORS == BKD_CYL_COUNT + 1, "the sensors are the cylinders and the swing");

static uint32_t active_faults(const struct bkd_engine *e, uint64_t t, bool tracked, uint8_t stale)
{
	uint32_t on = 0;

	for (unsigned s = 0; s < J1939_SENSORS; s++) {
		const struct bkd_sample *x = s < BKD_CYL_COUNT ? &e->cyl[s] : &e->swing;

		on |= dtc_stale(e, s, t) ? DTC_BIT(s, J1939_FAULT_STALE) : 0;
		on |= x->out_of_range ? DTC_BIT(s, J1939_FAULT_OUT_OF_RANGE) : 0;
		on |= x->fault ? DTC_BIT(s, J1939_FAULT_SENSOR) : 0;
		on |= x->bad_frame ? DTC_BIT(s, J1939_FAULT_BAD_FRAME) : 0;
	}
	on |= !tracked && stale == 0 ? DTC_BIT(0, J1939_FAULT_TRACKING_LOST) : 0;
	on |= !e->cfg.calibrated ? DTC_BIT(0, J1939_FAULT_NOT_CALIBRATED) : 0;
	return on;
}

/* The diagnostics learn the active set when it changes (the same set
 * again changes nothing in them, and building it is most of the cost). */
static void set_faults(struct bkd_engine *e, uint32_t on)
{
	struct j1939_dtc codes[J1939_DTC_MAX];
	size_t n = 0;

	if (e->ticked_faults && on == e->faults)
		return;
	e->faults = on;
	e->ticked_faults = true;
	for (unsigned s = 0; s < J1939_SENSORS; s++)
		for (int f = 0; f < J1939_FAULT_COUNT; f++)
			if ((on & DTC_BIT(s, f)) && n < J1939_DTC_MAX &&
			    j1939_fault_dtc((enum j1939_fault)f, s, &codes[n]))
				n++;
	j1939_diag_set_active(&e->diag, codes, n);
}

void engine_set_active_faults(struct bkd_engine *e, uint64_t t, bool tracked, uint8_t stale)
{
	set_faults(e, active_faults(e, t, tracked, stale));
}
