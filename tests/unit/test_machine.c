/* SPDX-License-Identifier: MIT */
/*
 * test_machine.c - the machine model of a configuration: the reference
 * machine builds and passes machine_validate(); configurations whose keys
 * pass config_validate() but whose linkage cannot assemble at the pin pose or at the
 * stroke corners are refused with the reason, and machine_from_config()
 * refuses what no model can be built from.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "bucketd/config.h"
#include "bucketd/machine.h"

#define REF_PATH "etc/reference-machine.ini"

static void test_reference_machine(void **state)
{
	struct bkd_config cfg;
	struct bkd_linkage m;
	char err[BKD_ERR_MAX];

	(void)state;
	assert_int_equal(config_load(REF_PATH, &cfg, err, sizeof(err)), 0);
	assert_int_equal(machine_validate(&cfg, err, sizeof(err)), 0);
	assert_int_equal(machine_from_config(&cfg, &m, err, sizeof(err)), 0);
	for (int c = 0; c < BKD_CYL_COUNT; c++) {
		assert_true(m.dv_min[c] == cfg.retracted[c]);
		assert_true(m.dv_max[c] == cfg.retracted[c] + cfg.stroke[c]);
	}
	assert_true(m.search_lo < m.theta_pin[BKD_TH1] && m.theta_pin[BKD_TH1] < m.search_hi);
}

/* One key of the reference file changed: the keys are fine, the linkage
 * is not. */
static void test_cannot_assemble(void **state)
{
	static const struct {
		int cyl;
		bool stroke; /* else retracted */
		double value;
		const char *needle[3];
	} cases[] = {
		/* |di| + |ij| is 6.546 m: a 3.5 m stroke cannot extend that far. */
		{ BKD_CYL_STICK, true, 3.5, { "the linkage cannot assemble", "stick extended" } },
		/* |di| - |ij| is 3.580 m: a 3.5 m retracted stick passes its toggle. */
		{ BKD_CYL_STICK, false, 3.5, { "the linkage cannot assemble", "stick retracted" } },
		/* The boom branch ends near 9 m of cylinder: 10.85 m is past it. */
		{ BKD_CYL_BOOM, true, 5.0, { "the linkage cannot assemble", "boom extended" } },
		/* The pin pose has the boom cylinder at 7.111 m. */
		{ BKD_CYL_BOOM, false, 7.2,
		  { "the linkage cannot assemble", "boom cylinder", "outside its stroke" } },
		{ BKD_CYL_BUCKET, false, 1.0, { "bucket cylinder", "outside its stroke" } },
	};

	(void)state;
	for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
		struct bkd_config cfg;
		char err[BKD_ERR_MAX];

		assert_int_equal(config_load(REF_PATH, &cfg, err, sizeof(err)), 0);
		if (cases[i].stroke)
			cfg.stroke[cases[i].cyl] = cases[i].value;
		else
			cfg.retracted[cases[i].cyl] = cases[i].value;
		/* config.c does not look at the geometry */
		assert_int_equal(config_validate(&cfg, err, sizeof(err)), 0);
		err[0] = '\0';
		assert_int_equal(machine_validate(&cfg, err, sizeof(err)), -1);
		print_message("  refused: %s\n", err);
		for (size_t j = 0; j < 3 && cases[i].needle[j]; j++)
			if (!strstr(err, cases[i].needle[j]))
				fail_msg("message '%s' lacks '%s'", err, cases[i].needle[j]);
	}
}

static void test_from_config_refuses(void **state)
{
	struct bkd_config cfg;
	struct bkd_linkage m;
	char err[BKD_ERR_MAX];

	(void)state;
	config_defaults(&cfg);
	cfg.pin[BKD_PIN_J][0] = NAN;
	assert_int_equal(machine_from_config(&cfg, &m, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[pins] j: not finite"));
	/* machine_validate() says why the linkage cannot assemble */
	assert_int_equal(machine_validate(&cfg, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "the linkage cannot assemble: [pins] j: not finite"));

	config_defaults(&cfg);
	cfg.pin[BKD_PIN_J][0] = cfg.pin[BKD_PIN_I][0];
	cfg.pin[BKD_PIN_J][1] = cfg.pin[BKD_PIN_I][1];
	assert_int_equal(machine_from_config(&cfg, &m, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[pins] i and j coincide"));

	config_defaults(&cfg);
	cfg.stroke[BKD_CYL_STICK] = 0.0;
	assert_int_equal(machine_from_config(&cfg, &m, err, sizeof(err)), -1);
	assert_non_null(strstr(err, "[cylinders] stick: retracted and stroke"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_reference_machine),
		cmocka_unit_test(test_cannot_assemble),
		cmocka_unit_test(test_from_config_refuses),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
