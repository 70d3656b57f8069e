/* The fuzzy model as data: FLL read/write (tools/lib/fll), constant tables
 * (fgs_fuzzy_load, fgslam-fis compile), the predictor on a given engine,
 * and the tools that use them (fgslam-fis eval, fgslam-replay --fis,
 * fgslam-calibrate). Programs are run from build/bin (or $FGS_BIN_DIR),
 * test models read from tests/data (or $FGS_TEST_DATA); the compile test
 * needs a C compiler ($CC, else cc, with $FGS_SAN's flags when set) and
 * libfgslam.a beside the bin directory. The comparison with fuzzylite
 * itself is test_fis_crosscheck. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmocka.h>

#include "fgslam/predictor.h"
#include "fll.h"

static fgs_fuzzy a, b;      /* ~8 KiB each */
static fgs_predictor p, q;
static char dir[64];
static char err[FGS_FLL_ERROR_CHARS];

static const char *bin_dir(void)
{
    const char *d = getenv("FGS_BIN_DIR");
    return d != NULL ? d : "build/bin";
}

static const char *data_dir(void)
{
    const char *d = getenv("FGS_TEST_DATA");
    return d != NULL ? d : "tests/data";
}

static int setup(void **state)
{
    (void)state;
    strcpy(dir, "/tmp/fgs_test_fll_XXXXXX");
    return mkdtemp(dir) == NULL ? -1 : 0;
}

static int teardown(void **state)
{
    char cmd[128];
    (void)state;
    snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
    return system(cmd) == 0 ? 0 : -1;
}

/* Exit status of a shell command. */
static int run(const char *fmt, ...)
{
    char cmd[2048];
    va_list ap;
    int rc;
    va_start(ap, fmt);
    vsnprintf(cmd, sizeof cmd, fmt, ap);
    va_end(ap);
    rc = system(cmd);
    return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

static char *slurp(const char *path)
{
    FILE *f = fopen(path, "rb");
    char *s;
    long n;
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    n = ftell(f);
    fseek(f, 0, SEEK_SET);
    s = malloc((size_t)n + 1);
    assert_non_null(s);
    assert_int_equal(fread(s, 1, (size_t)n, f), (size_t)n);
    s[n] = '\0';
    fclose(f);
    return s;
}

static fgs_result parse(const char *text, fgs_fuzzy *f, fgs_fll_info *info)
{
    return fgs_fll_parse(text, strlen(text), f, info, err, sizeof err);
}

static void assert_same_engine(const fgs_fuzzy *x, const fgs_fuzzy *y)
{
    uint8_t v, t;
    uint16_t r;
    assert_int_equal(x->var_count, y->var_count);
    assert_int_equal(x->rule_count, y->rule_count);
    for (v = 0; v < x->var_count; v++) {
        const fgs_fuzzy_var *u = &x->vars[v], *w = &y->vars[v];
        assert_string_equal(u->name, w->name);
        assert_int_equal(u->is_output, w->is_output);
        assert_true(u->min == w->min && u->max == w->max);
        assert_int_equal(u->term_count, w->term_count);
        if (u->is_output) {
            assert_int_equal(u->resolution, w->resolution);
            assert_true(u->default_value == w->default_value);
        }
        for (t = 0; t < u->term_count; t++) {
            const fgs_fuzzy_term *s = &u->terms[t], *z = &w->terms[t];
            assert_string_equal(s->name, z->name);
            assert_int_equal(s->shape, z->shape);
            assert_memory_equal(s->params, z->params, sizeof s->params);
            assert_true(s->a == z->a && s->b == z->b && s->c == z->c && s->d == z->d);
            assert_true(s->rise == z->rise && s->fall == z->fall);
        }
    }
    for (r = 0; r < x->rule_count; r++) {
        assert_memory_equal(x->rules[r].antecedent, y->rules[r].antecedent, sizeof x->rules[r].antecedent);
        assert_int_equal(x->rules[r].output, y->rules[r].output);
        assert_int_equal(x->rules[r].output_term, y->rules[r].output_term);
    }
}

static char *write_fll(const fgs_fuzzy *f, const fgs_fll_info *info)
{
    size_t n = 0;
    char *text;
    assert_int_equal(fgs_fll_write(f, info, NULL, 0, &n), FGS_OK);
    text = malloc(n + 1);
    assert_non_null(text);
    assert_int_equal(fgs_fll_write(f, info, text, n + 1, &n), FGS_OK);
    assert_int_equal(strlen(text), n);
    return text;
}

/* ---- FLL text ------------------------------------------------------------------ */
static void test_export_reads_back_to_the_same_engine(void **state)
{
    static const uint16_t res[] = { 100, 257 };
    size_t i;
    (void)state;
    for (i = 0; i < 2; i++) {
        fgs_fll_info info;
        char *text;
        assert_int_equal(fgs_predictor_build_model(&a, res[i]), FGS_OK);
        text = write_fll(&a, NULL);
        assert_int_equal(parse(text, &b, &info), FGS_OK);
        assert_int_equal(info.warnings, 0);
        assert_string_equal(info.name, "fgslam");
        assert_same_engine(&a, &b);
        free(text);
    }
}

static const char *shapes_fll =
    "Engine: shapes\n"
    "InputVariable: x\n"
    "  range: 0 10\n"
    "  term: up Ramp 2 4\n"
    "  term: down Ramp 6 3\n"
    "  term: box Rectangle 1 5 1.0\n"
    "  term: tri_l Triangle -inf 2 7\n"
    "  term: tri_r Triangle 1 3 inf\n"
    "  term: trap_l Trapezoid -inf -inf 4 8\n"
    "  term: trap_r Trapezoid 2 5 inf inf\n"
    "OutputVariable: y\n"
    "  range: 0 1\n"
    "  defuzzifier: Centroid 50\n"
    "  default: 0.25\n"
    "  term: t Trapezoid 0 0.2 0.4 0.9\n"
    "  term: u Triangle 0 0.5 1\n"
    "RuleBlock:\n"
    "  implication: Minimum\n"
    "  rule: if x is up then y is t and y is u\n"
    "  rule: if x is box then y is u with 1\n";

static void check_term(const fgs_fuzzy_var *v, int t, fgs_fuzzy_shape shape, double p0, double p1, double p2, double p3)
{
    assert_int_equal(v->terms[t].shape, shape);
    assert_float_equal(FGS_TO_DOUBLE(v->terms[t].params[0]), p0, 1e-6);
    assert_float_equal(FGS_TO_DOUBLE(v->terms[t].params[1]), p1, 1e-6);
    assert_float_equal(FGS_TO_DOUBLE(v->terms[t].params[2]), p2, 1e-6);
    assert_float_equal(FGS_TO_DOUBLE(v->terms[t].params[3]), p3, 1e-6);
}

static void test_fll_shapes_map_to_engine_shapes(void **state)
{
    const fgs_fuzzy_var *x;
    (void)state;
    assert_int_equal(parse(shapes_fll, &a, NULL), FGS_OK);
    x = &a.vars[0];
    assert_int_equal(x->term_count, 7);
    check_term(x, 0, FGS_FUZZY_SHOULDER_RIGHT, 2, 4, 0, 0);  /* Ramp rising */
    check_term(x, 1, FGS_FUZZY_SHOULDER_LEFT, 3, 6, 0, 0);   /* Ramp falling: 1 up to 3 */
    check_term(x, 2, FGS_FUZZY_TRAPEZOID, 1, 1, 5, 5);       /* Rectangle, height 1 accepted */
    check_term(x, 3, FGS_FUZZY_SHOULDER_LEFT, 2, 7, 0, 0);   /* Triangle -inf b c */
    check_term(x, 4, FGS_FUZZY_SHOULDER_RIGHT, 1, 3, 0, 0);  /* Triangle a b inf */
    check_term(x, 5, FGS_FUZZY_SHOULDER_LEFT, 4, 8, 0, 0);
    check_term(x, 6, FGS_FUZZY_SHOULDER_RIGHT, 2, 5, 0, 0);
    /* membership agrees with fuzzylite's definitions at a few points */
    /* 1e-6 in float, one Q16.16 step (1.5e-5) in the fixed build */
    assert_float_equal(FGS_TO_DOUBLE(fgs_fuzzy_membership(&x->terms[1], FGS_R(4.5))), 0.5, FGS_FIXED ? 2e-5 : 1e-6);
    assert_float_equal(FGS_TO_DOUBLE(fgs_fuzzy_membership(&x->terms[2], FGS_R(5.0))), 1.0, 1e-6);
    assert_float_equal(FGS_TO_DOUBLE(fgs_fuzzy_membership(&x->terms[2], FGS_R(5.01))), 0.0, 1e-6);
    assert_float_equal(FGS_TO_DOUBLE(fgs_fuzzy_membership(&x->terms[3], FGS_R(0.5))), 1.0, 1e-6);
    assert_int_equal(a.vars[1].resolution, 50);
    assert_float_equal(FGS_TO_DOUBLE(a.vars[1].default_value), 0.25, 1e-6);
}

static void test_consequents_joined_by_and_become_one_rule_each(void **state)
{
    (void)state;
    assert_int_equal(parse(shapes_fll, &a, NULL), FGS_OK);
    assert_int_equal(a.rule_count, 3);
    assert_int_equal(a.rules[0].antecedent[0], 0);
    assert_int_equal(a.rules[1].antecedent[0], 0);
    assert_int_equal(a.rules[0].output_term, 0);
    assert_int_equal(a.rules[1].output_term, 1);
    assert_int_equal(a.rules[2].antecedent[0], 2);
}

/* base text, a line of it replaced: the refusal must name that line */
static const char *base_fll[] = {
    "Engine: t",                          /* 1 */
    "InputVariable: x",                   /* 2 */
    "  enabled: true",                    /* 3 */
    "  range: 0 1",                       /* 4 */
    "  term: lo Triangle 0 0 1",          /* 5 */
    "  term: hi Triangle 0 1 1",          /* 6 */
    "InputVariable: z",                   /* 7 */
    "  range: 0 1",                       /* 8 */
    "  term: lo Ramp 1 0",                /* 9 */
    "OutputVariable: y",                  /* 10 */
    "  range: 0 1",                       /* 11 */
    "  lock-previous: false",             /* 12 */
    "  aggregation: Maximum",             /* 13 */
    "  defuzzifier: Centroid 100",        /* 14 */
    "  default: 0",                       /* 15 */
    "  term: s Triangle 0 0.2 0.5",       /* 16 */
    "  term: l Triangle 0.5 0.8 1",       /* 17 */
    "RuleBlock: r",                       /* 18 */
    "  conjunction: Minimum",             /* 19 */
    "  implication: Minimum",             /* 20 */
    "  activation: General",              /* 21 */
    "  rule: if x is lo and z is lo then y is s", /* 22 */
    "  rule: if x is hi then y is l",     /* 23 */
};
#define BASE_LINES (sizeof base_fll / sizeof base_fll[0])

typedef struct refusal {
    unsigned line;        /* line replaced (1-based), 0: append */
    const char *text;
    fgs_result rc;
    const char *says;     /* part of the message */
} refusal;

static fgs_result parse_variant(const refusal *c)
{
    static char text[4096];
    size_t i;
    text[0] = '\0';
    for (i = 0; i < BASE_LINES; i++) {
        strcat(text, c->line == i + 1 ? c->text : base_fll[i]);
        strcat(text, "\n");
    }
    if (c->line == 0) {
        strcat(text, c->text);
        strcat(text, "\n");
    }
    return parse(text, &a, NULL);
}

static void check_refusals(const refusal *cases, size_t n)
{
    size_t i;
    for (i = 0; i < n; i++) {
        char want[32];
        fgs_result rc = parse_variant(&cases[i]);
        if (rc != cases[i].rc || strstr(err, cases[i].says) == NULL) {
            fail_msg("case '%s': got %d '%s'", cases[i].text, (int)rc, err);
        }
        snprintf(want, sizeof want, "line %u: ", cases[i].line == 0 ? (unsigned)BASE_LINES + 1 : cases[i].line);
        if (strncmp(err, want, strlen(want)) != 0) {
            fail_msg("case '%s': message '%s' does not start with '%s'", cases[i].text, err, want);
        }
    }
}

static void test_base_text_parses(void **state)
{
    refusal none = { 999, "", FGS_OK, "" };
    (void)state;
    assert_int_equal(parse_variant(&none), FGS_OK);
    assert_int_equal(a.rule_count, 2);
}

static void test_rule_blocks_keep_their_own_conjunction(void **state)
{
    static const char *text =
        "InputVariable: x\n  range: 0 1\n  term: t Ramp 0 1\nInputVariable: z\n  range: 0 1\n  term: t Ramp 0 1\n"
        "OutputVariable: y\n  range: 0 1\n  defuzzifier: Centroid\n  term: t Triangle 0 0.5 1\n"
        "RuleBlock: a\n  conjunction: none\n  implication: Minimum\n  rule: if x is t then y is t\n"
        "RuleBlock: b\n  conjunction: Minimum\n  implication: Minimum\n  rule: if x is t and z is t then y is t\n";
    (void)state;
    assert_int_equal(parse(text, &a, NULL), FGS_OK);
    assert_int_equal(a.rule_count, 2);
}

static void test_unsupported_features_are_refused_naming_the_line(void **state)
{
    static const refusal cases[] = {
        { 22, "  rule: if x is very lo then y is s", FGS_ERR_UNSUPPORTED, "hedge 'very'" },
        { 22, "  rule: if x is not lo then y is s", FGS_ERR_UNSUPPORTED, "hedge 'not'" },
        { 22, "  rule: if x is lo or z is lo then y is s", FGS_ERR_UNSUPPORTED, "'or'" },
        { 22, "  rule: if (x is lo and z is lo) then y is s", FGS_ERR_UNSUPPORTED, "parentheses" },
        { 22, "  rule: if x is lo then y is s with 0.5", FGS_ERR_UNSUPPORTED, "weight 0.5" },
        { 22, "  rule: if x is lo and x is hi then y is s", FGS_ERR_UNSUPPORTED, "twice" },
        { 22, "  rule: if y is s then y is l", FGS_ERR_UNSUPPORTED, "output variable 'y'" },
        { 14, "  defuzzifier: Bisector 100", FGS_ERR_UNSUPPORTED, "Bisector" },
        { 14, "  defuzzifier: WeightedAverage TakagiSugeno", FGS_ERR_UNSUPPORTED, "WeightedAverage" },
        { 13, "  aggregation: AlgebraicSum", FGS_ERR_UNSUPPORTED, "AlgebraicSum" },
        { 20, "  implication: AlgebraicProduct", FGS_ERR_UNSUPPORTED, "AlgebraicProduct" },
        { 19, "  conjunction: AlgebraicProduct", FGS_ERR_UNSUPPORTED, "AlgebraicProduct" },
        { 21, "  activation: Highest 2", FGS_ERR_UNSUPPORTED, "Highest" },
        { 16, "  term: s Gaussian 0.2 0.1", FGS_ERR_UNSUPPORTED, "Gaussian" },
        { 16, "  term: s Constant 0.2", FGS_ERR_UNSUPPORTED, "Constant" },
        { 16, "  term: s Triangle 0 0.2 0.5 0.5", FGS_ERR_UNSUPPORTED, "height 0.5" },
        { 16, "  term: s Triangle 0.5 0.2 0", FGS_ERR_UNSUPPORTED, "must not decrease" },
        { 16, "  term: s Ramp 0.3 0.3", FGS_ERR_UNSUPPORTED, "zero width" },
        { 16, "  term: s Triangle -inf 0.2 inf", FGS_ERR_UNSUPPORTED, "infinite" },
        { 12, "  lock-previous: true", FGS_ERR_UNSUPPORTED, "lock-previous" },
        { 3, "  enabled: false", FGS_ERR_UNSUPPORTED, "disabled" },
        { 4, "  range: 0 inf", FGS_ERR_UNSUPPORTED, "finite" },
        { 19, "  conjunction: none", FGS_ERR_UNSUPPORTED, "conjunction: none" },
        { 20, "  description: no implication here", FGS_ERR_UNSUPPORTED, "implication" },
        { 2, "InputVariable: x-ray", FGS_ERR_UNSUPPORTED, "x-ray" },
    };
    (void)state;
    /* the last three name another line than the one changed */
    check_refusals(cases, sizeof cases / sizeof cases[0] - 3);
    {
        refusal c = cases[22];
        c.line = 19;
        assert_int_equal(parse_variant(&c), FGS_ERR_UNSUPPORTED);
        assert_non_null(strstr(err, "line 22: ")); /* the rule using 'and' */
        c = cases[23];
        assert_int_equal(parse_variant(&c), FGS_ERR_UNSUPPORTED);
        assert_non_null(strstr(err, "line 18: ")); /* the RuleBlock */
        c = cases[24];
        check_refusals(&c, 1);
    }
}

static void test_malformed_text_is_refused_naming_the_line(void **state)
{
    static const refusal cases[] = {
        { 4, "  range: 0 one", FGS_ERR_PROTO, "two numbers" },
        { 4, "  colour: red", FGS_ERR_PROTO, "unknown InputVariable key 'colour'" },
        { 5, "  term: lo Triangle 0 1", FGS_ERR_PROTO, "takes 3 numbers" },
        { 5, "  term: lo Triangle 0 x 1", FGS_ERR_PROTO, "'x' is not a number" },
        { 6, "  term: lo Triangle 0 1 1", FGS_ERR_PROTO, "defined twice" },
        { 7, "InputVariable: x", FGS_ERR_PROTO, "defined twice" },
        { 14, "  defuzzifier: Centroid 1.5", FGS_ERR_PROTO, "whole number" },
        { 15, "  default: inf", FGS_ERR_PROTO, "default" },
        { 22, "  rule: if w is lo then y is s", FGS_ERR_PROTO, "unknown variable 'w'" },
        { 22, "  rule: if x is mid then y is s", FGS_ERR_PROTO, "'mid' is not a term of x" },
        { 22, "  rule: if x is lo y is s", FGS_ERR_PROTO, "expected 'then'" },
        { 22, "  rule: when x is lo then y is s", FGS_ERR_PROTO, "starts with 'if'" },
        { 22, "  rule: if x lo then y is s", FGS_ERR_PROTO, "expected 'is'" },
        { 22, "  rule: if x is lo then y is", FGS_ERR_PROTO, "ends inside" },
        { 22, "  rule: if x is lo then y is s extra", FGS_ERR_PROTO, "unexpected 'extra'" },
        { 22, "  no colon here", FGS_ERR_PROTO, "key: value" },
        { 1, "Gadget: t", FGS_ERR_PROTO, "outside any" },
    };
    (void)state;
    check_refusals(cases, sizeof cases / sizeof cases[0]);
    {
        refusal c = { 11, "  lock-range: false", FGS_ERR_PROTO, "y has no range" };
        assert_int_equal(parse_variant(&c), FGS_ERR_PROTO);
        assert_non_null(strstr(err, "line 10: y has no range"));
    }
}

static void test_capacities_are_full_errors_naming_the_line(void **state)
{
    char text[16384];
    int i;
    (void)state;
    /* a 16-character name */
    assert_int_equal(parse("InputVariable: abcdefghijklmnop\n  range: 0 1\n", &a, NULL), FGS_ERR_FULL);
    assert_non_null(strstr(err, "line 1: "));
    /* one term past FGS_FUZZY_MAX_TERMS */
    strcpy(text, "InputVariable: x\n  range: 0 1\n");
    for (i = 0; i <= FGS_FUZZY_MAX_TERMS; i++) {
        sprintf(text + strlen(text), "  term: t%d Triangle 0 0.5 1\n", i);
    }
    assert_int_equal(parse(text, &a, NULL), FGS_ERR_FULL);
    assert_non_null(strstr(err, "FGS_FUZZY_MAX_TERMS"));
    /* one rule past FGS_FUZZY_MAX_RULES */
    strcpy(text, "InputVariable: x\n  range: 0 1\n  term: t Triangle 0 0.5 1\nOutputVariable: y\n"
                 "  range: 0 1\n  defuzzifier: Centroid\n  term: t Triangle 0 0.5 1\n"
                 "RuleBlock:\n  implication: Minimum\n");
    for (i = 0; i <= FGS_FUZZY_MAX_RULES; i++) {
        strcat(text, "  rule: if x is t then y is t\n");
    }
    assert_int_equal(parse(text, &a, NULL), FGS_ERR_FULL);
    sprintf(text, "line %d: ", 10 + FGS_FUZZY_MAX_RULES);
    assert_non_null(strstr(err, text));
}

static void test_accepted_differences_are_warnings(void **state)
{
    fgs_fll_info info;
    char *text, path[128];
    (void)state;
    snprintf(path, sizeof path, "%s/simple_dimmer.fll", data_dir());
    assert_int_equal(fgs_fll_read_file(path, &a, &info, err, sizeof err), FGS_OK);
    assert_int_equal(info.warnings, 2); /* lock-range: false, default: nan */
    assert_non_null(strstr(info.warning, "lock-range"));
    assert_true(info.default_nan[1]);
    assert_false(info.default_nan[0]);
    assert_float_equal(FGS_TO_DOUBLE(a.vars[1].default_value), 1.0, 1e-6); /* the midpoint */
    assert_string_equal(info.name, "simple_dimmer");
    /* the nan survives a write */
    text = write_fll(&a, &info);
    assert_non_null(strstr(text, "default: nan"));
    free(text);
}

static void test_failed_parse_leaves_outputs_untouched(void **state)
{
    fgs_fll_info info;
    refusal bad = { 23, "  rule: if x is hi then y is huge", FGS_ERR_PROTO, "" };
    (void)state;
    memset(&a, 0x5a, sizeof a);
    memset(&b, 0x5a, sizeof b);
    memset(&info, 0x5a, sizeof info);
    {
        static char text[4096];
        size_t i;
        text[0] = '\0';
        for (i = 0; i < BASE_LINES; i++) {
            strcat(text, bad.line == i + 1 ? bad.text : base_fll[i]);
            strcat(text, "\n");
        }
        assert_int_equal(fgs_fll_parse(text, strlen(text), &a, &info, err, sizeof err), FGS_ERR_PROTO);
    }
    assert_memory_equal(&a, &b, sizeof a);
    assert_true(info.warnings == 0x5a5a5a5au);
    assert_int_equal(fgs_fll_read_file("/nonexistent/model.fll", &a, NULL, err, sizeof err), FGS_ERR_IO);
    assert_non_null(strstr(err, "/nonexistent/model.fll"));
    assert_memory_equal(&a, &b, sizeof a);
}

static void test_writers_size_their_text_and_refuse_short_buffers(void **state)
{
    size_t n = 0, m = 0;
    char *buf;
    (void)state;
    assert_int_equal(fgs_predictor_build_model(&a, 100), FGS_OK);
    assert_int_equal(fgs_fll_write(&a, NULL, NULL, 0, &n), FGS_OK);
    buf = malloc(n + 1);
    assert_non_null(buf);
    m = 12345;
    assert_int_equal(fgs_fll_write(&a, NULL, buf, n, &m), FGS_ERR_SIZE); /* no room for the NUL */
    assert_int_equal(m, 12345);
    assert_int_equal(fgs_fll_write(&a, NULL, buf, n + 1, &m), FGS_OK);
    assert_int_equal(m, n);
    assert_int_equal(buf[n], '\0');
    free(buf);
    assert_int_equal(fgs_fll_write_c(&a, "bad symbol", NULL, NULL, 0, &n), FGS_ERR_ARG);
    assert_int_equal(fgs_fll_write_c(&a, "good_symbol", NULL, NULL, 0, &n), FGS_OK);
    assert_true(n > 1000);
}

static void test_numbers_are_written_short_and_exact(void **state)
{
    char s[FGS_FLL_REAL_CHARS];
    (void)state;
    assert_string_equal(fgs_fll_format_real(FGS_R(0.35), s), "0.35");
    assert_string_equal(fgs_fll_format_real(0, s), "0");
    assert_string_equal(fgs_fll_format_real(FGS_R(-2.5), s), "-2.5");
    assert_true(FGS_FROM_DOUBLE(strtod(fgs_fll_format_real(FGS_DEG(2.0), s), NULL)) == FGS_DEG(2.0));
}

/* ---- constant tables -------------------------------------------------------------- */
static const fgs_fuzzy_term_def in_terms[] = {
    { "lo", FGS_FUZZY_SHOULDER_LEFT, { FGS_R(0.2), FGS_R(0.6), 0, 0 } },
    { "hi", FGS_FUZZY_SHOULDER_RIGHT, { FGS_R(0.4), FGS_R(0.9), 0, 0 } },
};
static const fgs_fuzzy_term_def out_terms[] = {
    { "small", FGS_FUZZY_TRIANGLE, { 0, FGS_R(1.0), FGS_R(2.5), 0 } },
    { "large", FGS_FUZZY_TRAPEZOID, { FGS_R(1.5), FGS_R(3.0), FGS_R(3.5), FGS_R(4.0) } },
};
static fgs_fuzzy_var_def vars_def[] = {
    { "x", false, 0, FGS_ONE, 0, 0, 2, in_terms },
    { "y", true, 0, FGS_I(4), FGS_R(0.75), 321, 2, out_terms },
};
static int8_t ante_def[] = { 0, -1, 1, -1 };
static uint8_t cons_def[] = { 1, 0, 1, 1 };
static const fgs_fuzzy_def small_def = { 2, vars_def, 2, ante_def, cons_def };

static void test_fuzzy_load_equals_the_add_calls(void **state)
{
    int8_t ante[1];
    uint8_t i;
    (void)state;
    fgs_fuzzy_init(&b);
    assert_int_equal(fgs_fuzzy_add_input(&b, "x", 0, FGS_ONE, NULL), FGS_OK);
    for (i = 0; i < 2; i++) {
        assert_int_equal(fgs_fuzzy_add_term(&b, 0, in_terms[i].name, in_terms[i].shape, in_terms[i].params, NULL), FGS_OK);
    }
    assert_int_equal(fgs_fuzzy_add_output(&b, "y", 0, FGS_I(4), NULL), FGS_OK);
    for (i = 0; i < 2; i++) {
        assert_int_equal(fgs_fuzzy_add_term(&b, 1, out_terms[i].name, out_terms[i].shape, out_terms[i].params, NULL), FGS_OK);
    }
    assert_int_equal(fgs_fuzzy_set_resolution(&b, 1, 321), FGS_OK);
    assert_int_equal(fgs_fuzzy_set_default(&b, 1, FGS_R(0.75)), FGS_OK);
    ante[0] = 0;
    assert_int_equal(fgs_fuzzy_add_rule(&b, ante, 1, 1, 0, NULL), FGS_OK);
    ante[0] = 1;
    assert_int_equal(fgs_fuzzy_add_rule(&b, ante, 1, 1, 1, NULL), FGS_OK);
    assert_int_equal(fgs_fuzzy_load(&a, &small_def), FGS_OK);
    assert_same_engine(&a, &b);
}

static void test_fuzzy_load_checks_everything_before_writing(void **state)
{
    fgs_fuzzy_def d = small_def;
    (void)state;
    memset(&a, 0x33, sizeof a);
    memcpy(&b, &a, sizeof a);
    vars_def[0].name = "9x";
    assert_int_equal(fgs_fuzzy_load(&a, &d), FGS_ERR_ARG);
    vars_def[0].name = "x";
    vars_def[1].resolution = FGS_FUZZY_MAX_RESOLUTION + 1;
    assert_int_equal(fgs_fuzzy_load(&a, &d), FGS_ERR_ARG);
    vars_def[1].resolution = 321;
    {
        static fgs_fuzzy_term_def many[FGS_FUZZY_MAX_TERMS + 1];
        static char names[FGS_FUZZY_MAX_TERMS + 1][8];
        int t;
        for (t = 0; t <= FGS_FUZZY_MAX_TERMS; t++) {
            snprintf(names[t], sizeof names[t], "t%d", t);
            many[t] = out_terms[0];
            many[t].name = names[t];
        }
        vars_def[1].terms = many;
        vars_def[1].term_count = FGS_FUZZY_MAX_TERMS + 1;
        assert_int_equal(fgs_fuzzy_load(&a, &d), FGS_ERR_FULL);
        vars_def[1].term_count = 2;
        vars_def[1].terms = out_terms;
    }
    ante_def[2] = 2; /* no term 2 of x */
    assert_int_equal(fgs_fuzzy_load(&a, &d), FGS_ERR_ARG);
    ante_def[2] = 1;
    ante_def[1] = 0; /* an output in an antecedent */
    assert_int_equal(fgs_fuzzy_load(&a, &d), FGS_ERR_ARG);
    ante_def[1] = -1;
    cons_def[0] = 0; /* consequent on an input */
    assert_int_equal(fgs_fuzzy_load(&a, &d), FGS_ERR_ARG);
    cons_def[0] = 1;
    d.antecedents = NULL;
    assert_int_equal(fgs_fuzzy_load(&a, &d), FGS_ERR_ARG);
    d = small_def;
    d.rule_count = FGS_FUZZY_MAX_RULES + 1;
    assert_int_equal(fgs_fuzzy_load(&a, &d), FGS_ERR_FULL);
    assert_memory_equal(&a, &b, sizeof a);
    assert_int_equal(fgs_fuzzy_load(&a, &small_def), FGS_OK);
}

/* Runs engine over rows of inputs and prints "%a" of each output, the way
 * the compiled-table driver does. */
static void print_outputs(fgs_fuzzy *f, const double *rows, int n, int k, FILE *out)
{
    int r;
    uint8_t v;
    for (r = 0; r < n; r++) {
        int i = 0;
        for (v = 0; v < f->var_count; v++) {
            if (!f->vars[v].is_output) {
                assert_int_equal(fgs_fuzzy_set_input(f, v, FGS_FROM_DOUBLE(rows[r * k + i])), FGS_OK);
                i++;
            }
        }
        fgs_fuzzy_process(f);
        for (v = 0; v < f->var_count; v++) {
            fgs_real y;
            bool fired;
            if (f->vars[v].is_output) {
                assert_int_equal(fgs_fuzzy_output(f, v, &y, &fired), FGS_OK);
                fprintf(out, " %a %d", FGS_TO_DOUBLE(y), (int)fired);
            }
        }
        fprintf(out, "\n");
    }
}

static const char *driver_c =
    "#include <stdio.h>\n"
    "#include \"fgslam/fuzzy.h\"\n"
    "extern const fgs_fuzzy_def TABLE;\n"
    "static fgs_fuzzy f;\n"
    "int main(void)\n"
    "{\n"
    "    double x;\n"
    "    uint8_t v;\n"
    "    if (fgs_fuzzy_load(&f, &TABLE) != FGS_OK) return 2;\n"
    "    for (;;) {\n"
    "        for (v = 0; v < f.var_count; v++) {\n"
    "            if (f.vars[v].is_output) continue;\n"
    "            if (scanf(\"%lf\", &x) != 1) return 0;\n"
    "            fgs_fuzzy_set_input(&f, v, FGS_FROM_DOUBLE(x));\n"
    "        }\n"
    "        fgs_fuzzy_process(&f);\n"
    "        for (v = 0; v < f.var_count; v++) {\n"
    "            fgs_real y; bool fired;\n"
    "            if (!f.vars[v].is_output) continue;\n"
    "            fgs_fuzzy_output(&f, v, &y, &fired);\n"
    "            printf(\" %a %d\", FGS_TO_DOUBLE(y), (int)fired);\n"
    "        }\n"
    "        printf(\"\\n\");\n"
    "    }\n"
    "}\n";

/* fgslam-fis compile on fll, the output compiled with the project's flags
 * into a driver, its outputs on pseudo-random rows compared bit for bit with
 * the FLL-loaded engine's. */
static void compile_and_compare(const char *fll, const char *symbol)
{
    const char *cc = getenv("CC") != NULL ? getenv("CC") : "cc";
    const char *san = getenv("FGS_SAN") != NULL ? getenv("FGS_SAN") : ""; /* make SANITIZE=1 exports it */
    const char *runner = getenv("FGS_TEST_RUNNER"); /* the emulator of a cross build */
    char path[256], *got, *want;
    double rows[600 * FGS_FUZZY_MAX_VARS];
    int n = 600, k = 0, r, i;
    uint32_t s = 12345;
    uint8_t v;
    FILE *f;
    assert_int_equal(fgs_fll_read_file(fll, &a, NULL, err, sizeof err), FGS_OK);
    for (v = 0; v < a.var_count; v++) {
        k += !a.vars[v].is_output;
    }
    assert_int_equal(run("%s/fgslam-fis compile %s --symbol %s > %s/table.c 2>/dev/null", bin_dir(), fll, symbol, dir), 0);
    snprintf(path, sizeof path, "%s/driver.c", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    fputs(driver_c, f);
    fclose(f);
    /* the table must also build for the Q16.16 core */
    assert_int_equal(run("%s -std=c99 -Wall -Wextra -Werror -pedantic -Iinclude -DFGS_FIXED=1 -c %s/table.c -o %s/t16.o",
                         cc, dir, dir), 0);
    /* the driver is built like this build's library (FIXED=1, CROSS=: make passes CC) */
    assert_int_equal(run("%s -std=c99 -Wall -Wextra -Werror -pedantic %s %s -Iinclude -DTABLE=%s %s/table.c %s/driver.c "
                         "%s/../libfgslam.a -lm -o %s/driver",
                         cc, san, FGS_FIXED ? "-DFGS_FIXED=1" : "", symbol, dir, dir, bin_dir(), dir), 0);
    snprintf(path, sizeof path, "%s/rows.txt", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    for (r = 0; r < n; r++) {
        i = 0;
        for (v = 0; v < a.var_count; v++) {
            if (!a.vars[v].is_output) {
                double lo = FGS_TO_DOUBLE(a.vars[v].min), hi = FGS_TO_DOUBLE(a.vars[v].max);
                s = s * 1664525u + 1013904223u;
                rows[r * k + i] = lo + (hi - lo) * ((double)(s >> 8) / 16777216.0);
                fprintf(f, "%.17g ", rows[r * k + i]);
                i++;
            }
        }
        fprintf(f, "\n");
    }
    fclose(f);
    assert_int_equal(run("%s %s/driver < %s/rows.txt > %s/got.txt", runner != NULL ? runner : "", dir, dir, dir), 0);
    snprintf(path, sizeof path, "%s/want.txt", dir);
    f = fopen(path, "w");
    assert_non_null(f);
    print_outputs(&a, rows, n, k, f);
    fclose(f);
    snprintf(path, sizeof path, "%s/got.txt", dir);
    got = slurp(path);
    snprintf(path, sizeof path, "%s/want.txt", dir);
    want = slurp(path);
    assert_true(strlen(want) > 1000);
    assert_string_equal(got, want);
    free(got);
    free(want);
}

static void test_compiled_table_equals_the_fll_engine(void **state)
{
    char fll[256];
    (void)state;
    snprintf(fll, sizeof fll, "%s/predictor.fll", dir);
    assert_int_equal(run("%s/fgslam-fis export > %s", bin_dir(), fll), 0);
    compile_and_compare(fll, "fgs_predictor_table");
    snprintf(fll, sizeof fll, "%s/shoulders.fll", data_dir());
    compile_and_compare(fll, "climate_table");
}

/* ---- the predictor on a given engine ----------------------------------------------- */
static fgs_prediction step(fgs_predictor *pr, double dist, double turn, double dt)
{
    fgs_pose m;
    fgs_prediction out;
    m.x = FGS_FROM_DOUBLE(dist);
    m.y = 0;
    m.theta = FGS_FROM_DOUBLE(turn);
    assert_int_equal(fgs_predictor_step(pr, &m, FGS_FROM_DOUBLE(dt), &out), FGS_OK);
    return out;
}

/* field by field: the struct's padding is not part of the result */
static void assert_same_prediction(const fgs_prediction *x, const fgs_prediction *y)
{
    assert_true(x->drift_rad == y->drift_rad && x->translational_m == y->translational_m);
    assert_true(x->rotational_rad == y->rotational_rad && x->vehicle_theta_rad == y->vehicle_theta_rad);
    assert_true(x->vehicle_s_m == y->vehicle_s_m && x->step_r_s_m == y->step_r_s_m);
    assert_true(x->step_r_theta_rad == y->step_r_theta_rad && x->r_s_m == y->r_s_m);
    assert_true(x->r_theta_rad == y->r_theta_rad);
    assert_int_equal(x->samples, y->samples);
}

static void test_predictor_on_the_exported_model_predicts_the_same(void **state)
{
    fgs_predictor_config cfg;
    char *text;
    int i;
    (void)state;
    fgs_predictor_config_default(&cfg);
    assert_int_equal(fgs_predictor_init(&p, &cfg), FGS_OK);
    text = write_fll(&p.engine, NULL);
    assert_int_equal(parse(text, &a, NULL), FGS_OK);
    free(text);
    assert_int_equal(fgs_predictor_init_engine(&q, &cfg, &a), FGS_OK);
    for (i = 0; i < 40; i++) {
        double d = 0.05 * i, t = 0.03 * (i % 7) - 0.1, dt = 0.5 + 0.1 * (i % 5);
        fgs_prediction x = step(&p, d, t, dt), y = step(&q, d, t, dt);
        assert_same_prediction(&x, &y);
        if (i % 9 == 8) {
            fgs_predictor_reset(&p);
            fgs_predictor_reset(&q);
        }
    }
}

static const char *two_output_fll =
    "InputVariable: distance\n  range: 0 2\n  term: short Ramp 1 0\n  term: long Ramp 0 1\n"
    "InputVariable: lin_velocity\n  range: 0 2\n  term: slow Ramp 2 0\n  term: fast Ramp 0 2\n"
    "OutputVariable: trans_error\n  range: 0 0.2\n  defuzzifier: Centroid 100\n"
    "  term: s Triangle 0 0 0.1\n  term: l Triangle 0.1 0.2 0.2\n"
    "OutputVariable: rot_error\n  range: 0.1 0.3\n  defuzzifier: Centroid 100\n"
    "  term: s Triangle 0.1 0.1 0.2\n  term: l Triangle 0.2 0.3 0.3\n"
    "RuleBlock:\n  implication: Minimum\n"
    "  rule: if distance is short then trans_error is s\n"
    "  rule: if distance is long then trans_error is l\n"
    "  rule: if lin_velocity is slow then rot_error is s\n"
    "  rule: if lin_velocity is fast then rot_error is l\n";

static void test_predictor_takes_any_engine_with_the_role_names(void **state)
{
    fgs_predictor_config cfg;
    fgs_prediction r1, r2;
    (void)state;
    fgs_predictor_config_default(&cfg);
    assert_int_equal(parse(two_output_fll, &a, NULL), FGS_OK);
    assert_int_equal(fgs_predictor_check_engine(&a), FGS_OK);
    assert_int_equal(fgs_predictor_init_engine(&q, &cfg, &a), FGS_OK);
    r1 = step(&q, 0.2, 0.0, 1.0);
    /* absent outputs add nothing: r_s is trans_error alone, r_theta rot_error alone */
    assert_true(r1.vehicle_s_m == 0 && r1.drift_rad == 0 && r1.vehicle_theta_rad == 0);
    assert_true(r1.step_r_s_m == r1.translational_m);
    assert_true(r1.step_r_theta_rad == r1.rotational_rad);
    /* velocity is capped at the universe's top (2 m/s), not at the built-in 0.7 */
    fgs_predictor_reset(&q);
    r1 = step(&q, 1.0, 0.0, 1.0);
    fgs_predictor_reset(&q);
    r2 = step(&q, 1.0, 0.0, 0.6); /* 1.67 m/s */
    assert_true(r2.rotational_rad > r1.rotational_rad);
}

/* two_output_fll as constant tables */
static const fgs_fuzzy_term_def d_terms[] = {
    { "short", FGS_FUZZY_SHOULDER_LEFT, { 0, FGS_R(1.0), 0, 0 } },
    { "long", FGS_FUZZY_SHOULDER_RIGHT, { 0, FGS_R(1.0), 0, 0 } },
};
static const fgs_fuzzy_term_def v_terms[] = {
    { "slow", FGS_FUZZY_SHOULDER_LEFT, { 0, FGS_R(2.0), 0, 0 } },
    { "fast", FGS_FUZZY_SHOULDER_RIGHT, { 0, FGS_R(2.0), 0, 0 } },
};
static const fgs_fuzzy_term_def t_terms[] = {
    { "s", FGS_FUZZY_TRIANGLE, { 0, 0, FGS_R(0.1), 0 } },
    { "l", FGS_FUZZY_TRIANGLE, { FGS_R(0.1), FGS_R(0.2), FGS_R(0.2), 0 } },
};
static fgs_fuzzy_term_def r_terms[] = {
    { "s", FGS_FUZZY_TRIANGLE, { FGS_R(0.1), FGS_R(0.1), FGS_R(0.2), 0 } },
    { "l", FGS_FUZZY_TRIANGLE, { FGS_R(0.2), FGS_R(0.3), FGS_R(0.3), 0 } },
};
static fgs_fuzzy_var_def two_vars[] = {
    { "distance", false, 0, FGS_R(2.0), 0, 0, 2, d_terms },
    { "lin_velocity", false, 0, FGS_R(2.0), 0, 0, 2, v_terms },
    { "trans_error", true, 0, FGS_R(0.2), 0, 100, 2, t_terms },
    { "rot_error", true, FGS_R(0.1), FGS_R(0.3), 0, 100, 2, r_terms },
};
static const int8_t two_ante[] = { 0, -1, -1, -1, 1, -1, -1, -1, -1, 0, -1, -1, -1, 1, -1, -1 };
static const uint8_t two_cons[] = { 2, 0, 2, 1, 3, 0, 3, 1 };
static const fgs_fuzzy_def two_def = { 4, two_vars, 4, two_ante, two_cons };

static void test_predictor_loads_compiled_tables_in_place(void **state)
{
    fgs_predictor_config cfg;
    int i;
    (void)state;
    fgs_predictor_config_default(&cfg);
    assert_int_equal(parse(two_output_fll, &a, NULL), FGS_OK);
    two_vars[2].default_value = a.vars[2].default_value; /* the FLL leaves the midpoints */
    two_vars[3].default_value = a.vars[3].default_value;
    assert_int_equal(fgs_predictor_init_engine(&q, &cfg, &a), FGS_OK);
    assert_int_equal(fgs_predictor_init(&p, &cfg), FGS_OK);
    assert_int_equal(fgs_predictor_load(&p, &two_def), FGS_OK);
    assert_same_engine(&p.engine, &a);
    assert_memory_equal(p.role, q.role, sizeof p.role);
    for (i = 0; i < 10; i++) {
        fgs_prediction x = step(&p, 0.2 * i, 0.05, 1.0), y = step(&q, 0.2 * i, 0.05, 1.0);
        assert_same_prediction(&x, &y);
    }
    /* refused before anything is written: a name no role has, a bad term */
    memcpy(&q, &p, sizeof p);
    two_vars[1].name = "speed";
    assert_int_equal(fgs_predictor_load(&p, &two_def), FGS_ERR_ARG);
    two_vars[1].name = "lin_velocity";
    r_terms[1].params[0] = FGS_R(0.5); /* 0.5 > 0.3: decreasing vertices */
    assert_int_equal(fgs_predictor_load(&p, &two_def), FGS_ERR_ARG);
    r_terms[1].params[0] = FGS_R(0.2);
    assert_memory_equal(&p, &q, sizeof p);
}

static void test_engines_that_cannot_be_predictors_are_refused(void **state)
{
    static const char *bad[] = {
        /* no heading output */
        "InputVariable: distance\n  range: 0 2\n  term: s Ramp 1 0\nOutputVariable: trans_error\n  range: 0 1\n"
        "  defuzzifier: Centroid\n  term: s Triangle 0 0 1\nRuleBlock:\n  implication: Minimum\n"
        "  rule: if distance is s then trans_error is s\n",
        /* a variable no role names */
        "InputVariable: speed\n  range: 0 2\n  term: s Ramp 1 0\nOutputVariable: trans_error\n  range: 0 1\n"
        "  defuzzifier: Centroid\n  term: s Triangle 0 0 1\nOutputVariable: drift\n  range: 0 1\n"
        "  defuzzifier: Centroid\n  term: s Triangle 0 0 1\n",
        /* drift as an input */
        "InputVariable: drift\n  range: 0 2\n  term: s Ramp 1 0\nOutputVariable: trans_error\n  range: 0 1\n"
        "  defuzzifier: Centroid\n  term: s Triangle 0 0 1\nOutputVariable: rot_error\n  range: 0 1\n"
        "  defuzzifier: Centroid\n  term: s Triangle 0 0 1\n",
        /* a radius universe below 0 */
        "InputVariable: distance\n  range: 0 2\n  term: s Ramp 1 0\nOutputVariable: trans_error\n  range: -1 1\n"
        "  defuzzifier: Centroid\n  term: s Triangle 0 0 1\nOutputVariable: rot_error\n  range: 0 1\n"
        "  defuzzifier: Centroid\n  term: s Triangle 0 0 1\n",
    };
    fgs_predictor_config cfg;
    size_t i;
    (void)state;
    fgs_predictor_config_default(&cfg);
    assert_int_equal(fgs_predictor_init(&p, &cfg), FGS_OK);
    memcpy(&q, &p, sizeof p);
    for (i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        if (parse(bad[i], &a, NULL) != FGS_OK) {
            fail_msg("case %u does not parse: %s", (unsigned)i, err);
        }
        assert_int_equal(fgs_predictor_check_engine(&a), FGS_ERR_ARG);
        assert_int_equal(fgs_predictor_set_engine(&p, &a), FGS_ERR_ARG);
        assert_memory_equal(&p, &q, sizeof p);
    }
    assert_int_equal(fgs_predictor_set_engine(NULL, &a), FGS_ERR_ARG);
    assert_int_equal(fgs_predictor_build_model(&a, 0), FGS_ERR_ARG);
}

/* ---- the tools ------------------------------------------------------------------- */
static void test_eval_prints_fld_rows_with_nan_where_nothing_fired(void **state)
{
    char path[256], *out;
    (void)state;
    snprintf(path, sizeof path, "%s/rows.txt", dir);
    {
        FILE *f = fopen(path, "w");
        assert_non_null(f);
        fputs("#@ambient\n0\n0.25\n\n0.75 9 9\n1\n", f);
        fclose(f);
    }
    assert_int_equal(run("%s/fgslam-fis eval --fis %s/simple_dimmer.fll --decimals 4 < %s > %s/out.txt 2>/dev/null",
                         bin_dir(), data_dir(), path, dir), 0);
    snprintf(path, sizeof path, "%s/out.txt", dir);
    out = slurp(path);
    /* DARK alone at 0.25: power HIGH, centroid 1.5 (a symmetric triangle) */
    assert_string_equal(out, "ambient power\n0.0000 nan\n0.2500 1.5000\n0.7500 0.5000\n1.0000 nan\n");
    free(out);
    /* a short row is an input error */
    snprintf(path, sizeof path, "%s/bad.txt", dir);
    {
        FILE *f = fopen(path, "w");
        assert_non_null(f);
        fputs("0.1 0.2\n0.3\n", f);
        fclose(f);
    }
    assert_int_equal(run("%s/fgslam-fis eval --fis %s/shoulders.fll < %s > /dev/null 2>&1", bin_dir(), data_dir(), path),
                     2);
    assert_int_equal(run("%s/fgslam-fis eval --fis %s/nothing.fll < /dev/null > /dev/null 2>&1", bin_dir(), dir), 2);
}

/* A small replay log: the robot drives 0.3 m a scan along x in a corridor. */
static void write_log(const char *path, int scans)
{
    FILE *f = fopen(path, "w");
    int i, k;
    assert_non_null(f);
    fprintf(f, "PARAM robot_frontlaser_offset 0.0 nohost 0\n");
    for (i = 0; i < scans; i++) {
        double x = 0.3 * i;
        fprintf(f, "FLASER 181");
        for (k = 0; k < 181; k++) {
            double ang = (k - 90) * 0.0174532925199433, s = sin(ang), c = cos(ang), r = 40.0;
            if (fabs(s) > 1e-6) r = fmin(r, 1.5 / fabs(s));
            if (c > 1e-6) r = fmin(r, (20.0 - x) / c);
            fprintf(f, " %.3f", r);
        }
        fprintf(f, " %.4f 0 0 %.4f 0 0 %.3f test %.3f\n", x, x, 100.0 + i, 100.0 + i);
    }
    fclose(f);
}

static double mean_column(const char *stats, int col)
{
    FILE *f = fopen(stats, "r");
    char line[512];
    double sum = 0.0;
    int n = 0;
    assert_non_null(f);
    assert_non_null(fgets(line, sizeof line, f)); /* header */
    while (fgets(line, sizeof line, f) != NULL) {
        char *p = line;
        int c;
        for (c = 0; c < col; c++) {
            p = strchr(p, ',');
            assert_non_null(p);
            p++;
        }
        sum += strtod(p, NULL);
        n++;
    }
    fclose(f);
    assert_true(n > 0);
    return sum / n;
}

static void test_replay_uses_the_fis_model(void **state)
{
    char log[128], fll[128], stats[160];
    double rs_builtin, rs_wide;
    (void)state;
    snprintf(log, sizeof log, "%s/corridor.log", dir);
    write_log(log, 8);
    /* the built-in model with the vehicle position universe stretched x2 */
    assert_int_equal(fgs_predictor_build_model(&a, 100), FGS_OK);
    {
        uint8_t v;
        char *text;
        FILE *f;
        fgs_fuzzy_var old;
        uint8_t t;
        assert_int_equal(fgs_fuzzy_find_var(&a, "vehicle_pos", &v), FGS_OK);
        old = a.vars[v];
        /* universe and terms stretched about min, so every value moves up */
        a.vars[v].max = a.vars[v].min + 2 * (a.vars[v].max - a.vars[v].min);
        a.vars[v].term_count = 0;
        for (t = 0; t < old.term_count; t++) {
            fgs_real pr[4];
            int i;
            for (i = 0; i < 4; i++) {
                pr[i] = old.terms[t].params[i] == 0 ? 0 : old.min + 2 * (old.terms[t].params[i] - old.min);
            }
            assert_int_equal(fgs_fuzzy_add_term(&a, v, old.terms[t].name, old.terms[t].shape, pr, NULL), FGS_OK);
        }
        text = write_fll(&a, NULL);
        snprintf(fll, sizeof fll, "%s/wide.fll", dir);
        f = fopen(fll, "w");
        assert_non_null(f);
        fputs(text, f);
        fclose(f);
        free(text);
    }
    assert_int_equal(run("%s/fgslam-replay %s -o %s/r0 --odometry-only --quiet --map-size 512", bin_dir(), log, dir), 0);
    assert_int_equal(run("%s/fgslam-replay %s -o %s/r1 --odometry-only --quiet --map-size 512 --fis %s", bin_dir(), log,
                         dir, fll), 0);
    snprintf(stats, sizeof stats, "%s/r0/stats.csv", dir);
    rs_builtin = mean_column(stats, 2);
    snprintf(stats, sizeof stats, "%s/r1/stats.csv", dir);
    rs_wide = mean_column(stats, 2);
    assert_true(rs_wide > rs_builtin + 0.01);
    /* an unreadable model or one that is no predictor model: input error */
    assert_int_equal(run("%s/fgslam-replay %s -o %s/r2 --quiet --fis %s/missing.fll 2>/dev/null", bin_dir(), log, dir,
                         dir), 2);
    assert_int_equal(run("%s/fgslam-replay %s -o %s/r2 --quiet --fis %s/simple_dimmer.fll 2>/dev/null", bin_dir(), log,
                         dir, data_dir()), 2);
}

/* Calibration data: steps of 0.1-1.2 m and turns up to 0.6 rad; the
 * odometry errs by a Gaussian position error of sd 0.005 + 0.02 * length and
 * a heading error of sd 0.5 deg + 3 deg per rad turned. */
static double gauss(uint32_t *s)
{
    double u1, u2;
    *s = *s * 1664525u + 1013904223u;
    u1 = ((double)(*s >> 8) + 1.0) / 16777217.0;
    *s = *s * 1664525u + 1013904223u;
    u2 = (double)(*s >> 8) / 16777216.0;
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

typedef struct cal_step {
    double dx, dy, dth, dt, e_s, e_th;
    bool push;
} cal_step;

/* push_every > 0: every push_every-th step the robot is also pushed 0.6 m
 * sideways and turned 25 deg, which the odometry never sees. */
static int write_calibration_data(const char *log, const char *truth, cal_step *st, int n, int push_every)
{
    FILE *fl = fopen(log, "w"), *ft = fopen(truth, "w");
    double tx = 0, ty = 0, tth = 0, ox = 5, oy = 5, oth = 0, t = 10.0;
    uint32_t s = 777;
    int i;
    assert_non_null(fl);
    assert_non_null(ft);
    for (i = 0; i <= n; i++) {
        fprintf(fl, "FLASER 3 1.0 1.0 1.0 %.9f %.9f %.9f %.9f %.9f %.9f %.6f test %.6f\n", ox, oy, oth, ox, oy, oth, t, t);
        fprintf(ft, "%.6f %.9f %.9f 0 0 0 %.12f %.12f\n", t, tx, ty, sin(tth / 2), cos(tth / 2));
        if (i < n) {
            double len, turn, ex, ey, eth;
            s = s * 1664525u + 1013904223u;
            len = 0.1 + 1.1 * (double)(s >> 8) / 16777216.0;
            s = s * 1664525u + 1013904223u;
            turn = 0.6 * ((double)(s >> 8) / 8388608.0 - 1.0);
            ex = (0.005 + 0.02 * len) * gauss(&s);
            ey = (0.005 + 0.02 * len) * gauss(&s);
            eth = (0.0087 + 0.052 * fabs(turn)) * gauss(&s);
            /* truth moves (len, 0, turn) in its frame; odometry (len + ex, ey, turn + eth) in its own */
            tx += len * cos(tth);
            ty += len * sin(tth);
            tth += turn;
            st[i].push = push_every > 0 && i % push_every == push_every - 1;
            if (st[i].push) {
                tx -= 0.6 * sin(tth);
                ty += 0.6 * cos(tth);
                tth += 0.436;
            }
            ox += (len + ex) * cos(oth) - ey * sin(oth);
            oy += (len + ex) * sin(oth) + ey * cos(oth);
            oth += turn + eth;
            st[i].dx = len + ex;
            st[i].dy = ey;
            st[i].dth = turn + eth;
            st[i].dt = 2.0;
            st[i].e_s = st[i].push ? hypot(ex, ey - 0.6) : hypot(ex, ey);
            st[i].e_th = st[i].push ? fabs(eth - 0.436) : fabs(eth);
            t += 2.0;
        }
    }
    fclose(fl);
    fclose(ft);
    return n;
}

/* Share of the steps whose errors the model's per-step radii cover, radii
 * scaled by k; the mean r_s. */
static void coverage(const fgs_fuzzy *model, const cal_step *st, int n, double k, double *cs, double *ct, double *mean_rs)
{
    fgs_predictor_config cfg;
    int i, a_s = 0, a_t = 0, m = 0;
    double sum = 0.0;
    fgs_predictor_config_default(&cfg);
    assert_int_equal(fgs_predictor_init_engine(&q, &cfg, model), FGS_OK);
    for (i = 0; i < n; i++) {
        fgs_prediction r;
        if (st[i].push) continue; /* not odometry error: left out of the share */
        m++;
        fgs_predictor_reset(&q);
        {
            fgs_pose m;
            m.x = FGS_FROM_DOUBLE(st[i].dx);
            m.y = FGS_FROM_DOUBLE(st[i].dy);
            m.theta = FGS_FROM_DOUBLE(st[i].dth);
            assert_int_equal(fgs_predictor_step(&q, &m, FGS_FROM_DOUBLE(st[i].dt), &r), FGS_OK);
        }
        a_s += st[i].e_s <= k * FGS_TO_DOUBLE(r.step_r_s_m);
        a_t += st[i].e_th <= k * FGS_TO_DOUBLE(r.step_r_theta_rad);
        sum += FGS_TO_DOUBLE(r.step_r_s_m);
    }
    *cs = (double)a_s / m;
    *ct = (double)a_t / m;
    *mean_rs = sum / m;
}

/* The calibration tests' files, in the suite's temp dir. */
typedef struct cal_files {
    char log[128], truth[128], fll[128];
} cal_files;

static void cal_files_init(cal_files *c)
{
    snprintf(c->log, sizeof c->log, "%s/cal.log", dir);
    snprintf(c->truth, sizeof c->truth, "%s/cal.tum", dir);
    snprintf(c->fll, sizeof c->fll, "%s/cal.fll", dir);
}

/* fgslam-calibrate on the files with the extra options; the fitted model
 * into a, its coverage of the odometry steps of st. */
static void calibrate_and_cover(const cal_files *c, const char *extra, const cal_step *st, int n, double *cs,
                                double *ct, double *rs)
{
    assert_int_equal(run("%s/fgslam-calibrate %s %s --coverage 0.95 %s -o %s 2>/dev/null", bin_dir(), c->log, c->truth,
                         extra, c->fll),
                     0);
    assert_int_equal(fgs_fll_read_file(c->fll, &a, NULL, err, sizeof err), FGS_OK);
    coverage(&a, st, n, 1.0, cs, ct, rs);
}

static void test_calibration_covers_the_stated_share_and_no_more(void **state)
{
    enum { N = 600 };
    static cal_step st[N];
    cal_files c = {"", "", ""};
    const char *log = c.log, *truth = c.truth, *fll = c.fll;
    double cs, ct, rs, cs0, ct0, rs0;
    (void)state;
    cal_files_init(&c);
    write_calibration_data(log, truth, st, N, 0);
    assert_int_equal(run("%s/fgslam-calibrate %s %s --coverage 0.9 -o %s 2>/dev/null", bin_dir(), log, truth, fll), 0);
    assert_int_equal(fgs_fll_read_file(fll, &a, NULL, err, sizeof err), FGS_OK);
    assert_int_equal(fgs_predictor_check_engine(&a), FGS_OK);
    coverage(&a, st, N, 1.0, &cs, &ct, &rs);
    assert_true(cs >= 0.9 && ct >= 0.9);
    /* not wider than needed: 3% narrower radii miss the target */
    coverage(&a, st, N, 0.97, &cs0, &ct0, &rs0);
    assert_true(cs0 < 0.9 && ct0 < 0.9);
    /* the built-in model, fitted to noisier odometry, over-covers this robot */
    assert_int_equal(fgs_predictor_build_model(&b, 100), FGS_OK);
    coverage(&b, st, N, 1.0, &cs0, &ct0, &rs0);
    assert_true(cs0 > 0.97 && rs < 0.8 * rs0);
    /* usage errors */
    assert_int_equal(run("%s/fgslam-calibrate %s 2>/dev/null", bin_dir(), log), 1);
    assert_int_equal(run("%s/fgslam-calibrate %s %s --coverage 2 2>/dev/null", bin_dir(), log, truth), 1);
    assert_int_equal(run("%s/fgslam-calibrate %s %s/missing.tum 2>/dev/null", bin_dir(), log, dir), 2);
}

/* Pushes (4 % of the steps, 0.6 m and 25 deg the odometry never saw) widen
 * every radius to cover them; --drop-pushes leaves them out and fits what
 * is left about as the push-free data are fitted. */
static void test_calibration_can_leave_pushes_out(void **state)
{
    enum { N = 600 };
    static cal_step st[N], clean[N];
    cal_files c = {"", "", ""};
    double cs, ct, rs_clean, rs_push, rs_drop;
    (void)state;
    cal_files_init(&c);
    write_calibration_data(c.log, c.truth, clean, N, 0);
    calibrate_and_cover(&c, "", clean, N, &cs, &ct, &rs_clean);
    write_calibration_data(c.log, c.truth, st, N, 25);
    calibrate_and_cover(&c, "", st, N, &cs, &ct, &rs_push);
    calibrate_and_cover(&c, "--drop-pushes 2", st, N, &cs, &ct, &rs_drop);
    print_message("mean r_s: %.4f m without pushes, %.4f with, %.4f with --drop-pushes 2 (covering %.3f / %.3f)\n",
                  rs_clean, rs_push, rs_drop, cs, ct);
    assert_true(rs_push > 1.15 * rs_clean); /* the pushes widen it (1.24 x here) */
    assert_true(rs_drop < 1.1 * rs_clean && rs_drop > 0.9 * rs_clean); /* left out, it is the clean fit */
    assert_true(cs >= 0.9 && ct >= 0.9);                            /* and covers the odometry error */
    assert_int_equal(run("%s/fgslam-calibrate %s %s --drop-pushes 1 2>/dev/null", bin_dir(), c.log, c.truth), 1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_export_reads_back_to_the_same_engine),
        cmocka_unit_test(test_fll_shapes_map_to_engine_shapes),
        cmocka_unit_test(test_consequents_joined_by_and_become_one_rule_each),
        cmocka_unit_test(test_base_text_parses),
        cmocka_unit_test(test_rule_blocks_keep_their_own_conjunction),
        cmocka_unit_test(test_unsupported_features_are_refused_naming_the_line),
        cmocka_unit_test(test_malformed_text_is_refused_naming_the_line),
        cmocka_unit_test(test_capacities_are_full_errors_naming_the_line),
        cmocka_unit_test(test_accepted_differences_are_warnings),
        cmocka_unit_test(test_failed_parse_leaves_outputs_untouched),
        cmocka_unit_test(test_writers_size_their_text_and_refuse_short_buffers),
        cmocka_unit_test(test_numbers_are_written_short_and_exact),
        cmocka_unit_test(test_fuzzy_load_equals_the_add_calls),
        cmocka_unit_test(test_fuzzy_load_checks_everything_before_writing),
        cmocka_unit_test(test_compiled_table_equals_the_fll_engine),
        cmocka_unit_test(test_predictor_on_the_exported_model_predicts_the_same),
        cmocka_unit_test(test_predictor_takes_any_engine_with_the_role_names),
        cmocka_unit_test(test_predictor_loads_compiled_tables_in_place),
        cmocka_unit_test(test_engines_that_cannot_be_predictors_are_refused),
        cmocka_unit_test(test_eval_prints_fld_rows_with_nan_where_nothing_fired),
        cmocka_unit_test(test_replay_uses_the_fis_model),
        cmocka_unit_test(test_calibration_covers_the_stated_share_and_no_more),
        cmocka_unit_test(test_calibration_can_leave_pushes_out),
    };
    return cmocka_run_group_tests(tests, setup, teardown);
}
