/* FLL reader and writer, C-table writer (host side). The reader collects
 * the file into a plain description first (sections may come in any order,
 * rules may name variables defined after them), then builds the engine with
 * the fgs_fuzzy_add_* calls, into scratch storage copied out on success. */
#include "fll.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define LINE_CHARS 4096 /* longest FLL line accepted */
#define MAX_TOKENS 512

/* ---- numbers ---------------------------------------------------------------- */
const char *fgs_fll_format_real(fgs_real v, char buf[FGS_FLL_REAL_CHARS])
{
    int digits;
    double d = FGS_TO_DOUBLE(v);
    for (digits = 1; digits <= 17; digits++) {
        snprintf(buf, FGS_FLL_REAL_CHARS, "%.*g", digits, d);
        if (FGS_FROM_DOUBLE(strtod(buf, NULL)) == v) {
            break;
        }
    }
    if (strcmp(buf, "-0") == 0) {
        strcpy(buf, "0");
    }
    return buf;
}

/* Whole-token number; accepts inf / nan spellings (strtod's). */
static bool parse_number(const char *s, double *out)
{
    char *end;
    errno = 0;
    *out = strtod(s, &end);
    return end != s && *end == '\0' && errno != ERANGE;
}

/* ---- the collected description ----------------------------------------------- */
typedef struct pterm {
    char name[FGS_FUZZY_NAME_LEN];
    fgs_fuzzy_shape shape;
    double p[4];
    unsigned line;
} pterm;

typedef struct pvar {
    char name[FGS_FUZZY_NAME_LEN];
    bool is_output;
    unsigned line;
    bool have_range;
    double min, max;
    unsigned range_line;
    uint8_t nterms;
    pterm terms[FGS_FUZZY_MAX_TERMS];
    bool have_defuzz;
    uint16_t resolution;
    bool have_default;
    bool default_nan;
    double def;
} pvar;

typedef struct prule {
    unsigned line;
    unsigned block; /* index of its RuleBlock */
    char *text;     /* after "rule:" */
} prule;

#define MAX_BLOCKS 256

typedef enum section { SEC_NONE, SEC_ENGINE, SEC_INPUT, SEC_OUTPUT, SEC_RULES } section;

typedef struct parser {
    char *err;
    size_t errlen;
    unsigned line;
    section sec;
    bool have_engine;
    fgs_fll_info info;
    uint8_t nvars;
    pvar vars[FGS_FUZZY_MAX_VARS];
    size_t nrules, caprules;
    prule *rules;
    unsigned blocks;         /* RuleBlocks so far */
    bool conj_none[MAX_BLOCKS]; /* the block said "conjunction: none" */
    bool block_has_implication;
    unsigned block_line;
} parser;

static fgs_result fail(parser *ps, fgs_result rc, unsigned line, const char *fmt, ...)
{
    va_list ap;
    int n = 0;
    if (ps->err != NULL && ps->errlen > 0) {
        if (line > 0) {
            n = snprintf(ps->err, ps->errlen, "line %u: ", line);
        }
        if (n >= 0 && (size_t)n < ps->errlen) {
            va_start(ap, fmt);
            vsnprintf(ps->err + n, ps->errlen - (size_t)n, fmt, ap);
            va_end(ap);
        }
    }
    return rc;
}

static void warn(parser *ps, const char *fmt, ...)
{
    va_list ap;
    if (ps->info.warnings++ == 0) {
        int n = snprintf(ps->info.warning, sizeof ps->info.warning, "line %u: ", ps->line);
        va_start(ap, fmt);
        vsnprintf(ps->info.warning + n, sizeof ps->info.warning - (size_t)n, fmt, ap);
        va_end(ap);
    }
}

static bool ident_ok(const char *s)
{
    size_t i;
    for (i = 0; s[i] != '\0'; i++) {
        if (!(isalpha((unsigned char)s[i]) || s[i] == '_' || (i > 0 && isdigit((unsigned char)s[i])))) {
            return false;
        }
    }
    return i > 0;
}

/* A variable or term name the engine can hold. */
static fgs_result take_name(parser *ps, const char *s, char dst[FGS_FUZZY_NAME_LEN])
{
    if (!ident_ok(s)) {
        return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "name '%s': fgslam names are [A-Za-z_][A-Za-z0-9_]*", s);
    }
    if (strlen(s) >= FGS_FUZZY_NAME_LEN) {
        return fail(ps, FGS_ERR_FULL, ps->line, "name '%s' is longer than %d characters", s,
                    FGS_FUZZY_NAME_LEN - 1);
    }
    strcpy(dst, s);
    return FGS_OK;
}

static int tokenize(char *s, char **tok, int max)
{
    int n = 0;
    for (;;) {
        while (*s != '\0' && isspace((unsigned char)*s)) {
            s++;
        }
        if (*s == '\0' || n == max) {
            return n;
        }
        tok[n++] = s;
        while (*s != '\0' && !isspace((unsigned char)*s)) {
            s++;
        }
        if (*s != '\0') {
            *s++ = '\0';
        }
    }
}

static int find_var(const parser *ps, const char *name)
{
    int i;
    for (i = 0; i < ps->nvars; i++) {
        if (strcmp(ps->vars[i].name, name) == 0) {
            return i;
        }
    }
    return -1;
}

/* ---- terms ------------------------------------------------------------------ */
/* term: NAME Type p... [height] */
static fgs_result parse_term(parser *ps, pvar *v, char **tok, int n)
{
    pterm t;
    double p[5];
    int i, np = n - 2, need;
    const char *type;
    fgs_result rc;
    if (n < 2) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "term needs a name and a type");
    }
    memset(&t, 0, sizeof t);
    rc = take_name(ps, tok[0], t.name);
    if (rc != FGS_OK) {
        return rc;
    }
    for (i = 0; i < v->nterms; i++) {
        if (strcmp(v->terms[i].name, t.name) == 0) {
            return fail(ps, FGS_ERR_PROTO, ps->line, "term '%s' defined twice in %s", t.name, v->name);
        }
    }
    type = tok[1];
    if (strcmp(type, "Triangle") == 0) {
        need = 3;
    } else if (strcmp(type, "Trapezoid") == 0) {
        need = 4;
    } else if (strcmp(type, "Ramp") == 0 || strcmp(type, "Rectangle") == 0) {
        need = 2;
    } else {
        return fail(ps, FGS_ERR_UNSUPPORTED, ps->line,
                    "term type %s is not supported (fgslam: Triangle, Trapezoid, Ramp, Rectangle)", type);
    }
    if (np != need && np != need + 1) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "%s takes %d numbers (and an optional height), not %d", type,
                    need, np);
    }
    for (i = 0; i < np; i++) {
        if (!parse_number(tok[2 + i], &p[i]) || isnan(p[i])) {
            return fail(ps, FGS_ERR_PROTO, ps->line, "'%s' is not a number", tok[2 + i]);
        }
    }
    if (np == need + 1 && p[need] != 1.0) {
        return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "term height %s is not supported (fgslam: 1)", tok[2 + need]);
    }
    for (i = 1; i < need; i++) {
        if (p[i] < p[i - 1] && strcmp(type, "Ramp") != 0) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "%s vertices must not decrease", type);
        }
    }
    if (strcmp(type, "Triangle") == 0) {
        if (isinf(p[1]) || (isinf(p[0]) && isinf(p[2]))) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "this infinite Triangle has no fgslam shape");
        } else if (isinf(p[0])) { /* 1 up to b, falls to c */
            t.shape = FGS_FUZZY_SHOULDER_LEFT; t.p[0] = p[1]; t.p[1] = p[2];
        } else if (isinf(p[2])) { /* rises a..b, 1 after */
            t.shape = FGS_FUZZY_SHOULDER_RIGHT; t.p[0] = p[0]; t.p[1] = p[1];
        } else {
            t.shape = FGS_FUZZY_TRIANGLE; t.p[0] = p[0]; t.p[1] = p[1]; t.p[2] = p[2];
        }
    } else if (strcmp(type, "Trapezoid") == 0) {
        if (isinf(p[0]) && isinf(p[3])) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "this infinite Trapezoid has no fgslam shape");
        } else if (isinf(p[0])) { /* b may be -inf too: 1 up to c, falls to d */
            if (isinf(p[2])) {
                return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "this infinite Trapezoid has no fgslam shape");
            }
            t.shape = FGS_FUZZY_SHOULDER_LEFT; t.p[0] = p[2]; t.p[1] = p[3];
        } else if (isinf(p[3])) { /* rises a..b, 1 after */
            if (isinf(p[1])) {
                return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "this infinite Trapezoid has no fgslam shape");
            }
            t.shape = FGS_FUZZY_SHOULDER_RIGHT; t.p[0] = p[0]; t.p[1] = p[1];
        } else {
            t.shape = FGS_FUZZY_TRAPEZOID;
            for (i = 0; i < 4; i++) {
                t.p[i] = p[i];
            }
        }
    } else {
        if (isinf(p[0]) || isinf(p[1])) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "infinite %s vertices are not supported", type);
        }
        if (strcmp(type, "Ramp") == 0) {
            if (p[0] == p[1]) {
                return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "a Ramp of zero width is 0 everywhere");
            }
            /* Ramp start end: rising when start < end */
            t.shape = p[0] < p[1] ? FGS_FUZZY_SHOULDER_RIGHT : FGS_FUZZY_SHOULDER_LEFT;
            t.p[0] = p[0] < p[1] ? p[0] : p[1];
            t.p[1] = p[0] < p[1] ? p[1] : p[0];
        } else { /* Rectangle: 1 on [start, end] */
            t.shape = FGS_FUZZY_TRAPEZOID; t.p[0] = t.p[1] = p[0]; t.p[2] = t.p[3] = p[1];
        }
    }
    if (!(t.p[0] < t.p[t.shape == FGS_FUZZY_TRIANGLE ? 2 : (t.shape == FGS_FUZZY_TRAPEZOID ? 3 : 1)])) {
        return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "a term of zero width is not supported");
    }
    if (v->nterms >= FGS_FUZZY_MAX_TERMS) {
        return fail(ps, FGS_ERR_FULL, ps->line, "more than %d terms in %s (FGS_FUZZY_MAX_TERMS)", FGS_FUZZY_MAX_TERMS,
                    v->name);
    }
    t.line = ps->line;
    v->terms[v->nterms++] = t;
    return FGS_OK;
}

/* ---- sections --------------------------------------------------------------- */
static bool is_true(const char *s) { return strcmp(s, "true") == 0; }
static bool is_false(const char *s) { return strcmp(s, "false") == 0; }

static fgs_result need_bool(parser *ps, const char *key, int n, char **tok)
{
    if (n != 1 || !(is_true(tok[0]) || is_false(tok[0]))) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "%s takes true or false", key);
    }
    return FGS_OK;
}

static fgs_result variable_key(parser *ps, pvar *v, const char *key, char **tok, int n)
{
    fgs_result rc;
    if (strcmp(key, "enabled") == 0) {
        if ((rc = need_bool(ps, key, n, tok)) != FGS_OK) {
            return rc;
        }
        if (!is_true(tok[0])) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "disabled variables are not supported");
        }
    } else if (strcmp(key, "range") == 0) {
        if (n != 2 || !parse_number(tok[0], &v->min) || !parse_number(tok[1], &v->max)) {
            return fail(ps, FGS_ERR_PROTO, ps->line, "range takes two numbers");
        }
        if (!isfinite(v->min) || !isfinite(v->max) || !(v->min < v->max)) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "range must be finite with min < max");
        }
        v->have_range = true;
        v->range_line = ps->line;
    } else if (strcmp(key, "lock-range") == 0) {
        if ((rc = need_bool(ps, key, n, tok)) != FGS_OK) {
            return rc;
        }
        if (!v->is_output && is_false(tok[0])) {
            warn(ps, "lock-range: false on input %s: fgslam clamps inputs to the range", v->name);
        }
    } else if (strcmp(key, "term") == 0) {
        return parse_term(ps, v, tok, n);
    } else if (!v->is_output) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "unknown InputVariable key '%s'", key);
    } else if (strcmp(key, "aggregation") == 0) {
        if (n != 1 || strcmp(tok[0], "Maximum") != 0) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "aggregation %s is not supported (fgslam: Maximum)",
                        n > 0 ? tok[0] : "(empty)");
        }
    } else if (strcmp(key, "defuzzifier") == 0) {
        double r = FGS_FUZZY_DEFAULT_RESOLUTION;
        if (n < 1 || strcmp(tok[0], "Centroid") != 0) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "defuzzifier %s is not supported (fgslam: Centroid)",
                        n > 0 ? tok[0] : "(empty)");
        }
        if (n > 2 || (n == 2 && (!parse_number(tok[1], &r) || r != floor(r)))) {
            return fail(ps, FGS_ERR_PROTO, ps->line, "Centroid takes one whole number (the resolution)");
        }
        if (r < 1 || r > FGS_FUZZY_MAX_RESOLUTION) {
            return fail(ps, r < 1 ? FGS_ERR_PROTO : FGS_ERR_FULL, ps->line,
                        "Centroid resolution must be 1..%d (FGS_FUZZY_MAX_RESOLUTION)", FGS_FUZZY_MAX_RESOLUTION);
        }
        v->have_defuzz = true;
        v->resolution = (uint16_t)r;
    } else if (strcmp(key, "default") == 0) {
        if (n != 1 || !parse_number(tok[0], &v->def) || isinf(v->def)) {
            return fail(ps, FGS_ERR_PROTO, ps->line, "default takes a finite number or nan");
        }
        v->have_default = true;
        v->default_nan = isnan(v->def);
        if (v->default_nan) {
            warn(ps, "default: nan on %s: fgslam reports no rule fired and keeps the range midpoint", v->name);
        }
    } else if (strcmp(key, "lock-previous") == 0 || strcmp(key, "lock-valid") == 0) {
        if ((rc = need_bool(ps, key, n, tok)) != FGS_OK) {
            return rc;
        }
        if (!is_false(tok[0])) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "%s: true is not supported", key);
        }
    } else {
        return fail(ps, FGS_ERR_PROTO, ps->line, "unknown OutputVariable key '%s'", key);
    }
    return FGS_OK;
}

static fgs_result rules_key(parser *ps, const char *key, char **tok, int n, char *rest)
{
    fgs_result rc;
    const char *val = n > 0 ? tok[0] : "(empty)";
    if (strcmp(key, "enabled") == 0) {
        if ((rc = need_bool(ps, key, n, tok)) != FGS_OK) {
            return rc;
        }
        if (!is_true(tok[0])) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "disabled rule blocks are not supported");
        }
    } else if (strcmp(key, "conjunction") == 0) {
        if (n != 1 || (strcmp(val, "Minimum") != 0 && strcmp(val, "none") != 0)) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "conjunction %s is not supported (fgslam: Minimum)", val);
        }
        ps->conj_none[ps->blocks - 1] = strcmp(val, "none") == 0;
    } else if (strcmp(key, "disjunction") == 0) {
        /* never used: "or" is refused in the rules */
        if (n != 1) {
            return fail(ps, FGS_ERR_PROTO, ps->line, "disjunction takes one name");
        }
    } else if (strcmp(key, "implication") == 0) {
        if (n != 1 || strcmp(val, "Minimum") != 0) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "implication %s is not supported (fgslam: Minimum)", val);
        }
        ps->block_has_implication = true;
    } else if (strcmp(key, "activation") == 0) {
        if (n != 1 || strcmp(val, "General") != 0) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "activation %s is not supported (fgslam: General)", val);
        }
    } else if (strcmp(key, "rule") == 0) {
        prule *r;
        if (ps->nrules == ps->caprules) {
            size_t cap = ps->caprules != 0 ? 2 * ps->caprules : 64;
            prule *bigger = realloc(ps->rules, cap * sizeof *bigger);
            if (bigger == NULL) {
                return fail(ps, FGS_ERR_FULL, ps->line, "out of memory");
            }
            ps->rules = bigger;
            ps->caprules = cap;
        }
        r = &ps->rules[ps->nrules];
        r->line = ps->line;
        r->block = ps->blocks - 1;
        r->text = malloc(strlen(rest) + 1);
        if (r->text == NULL) {
            return fail(ps, FGS_ERR_FULL, ps->line, "out of memory");
        }
        strcpy(r->text, rest);
        ps->nrules++;
    } else {
        return fail(ps, FGS_ERR_PROTO, ps->line, "unknown RuleBlock key '%s'", key);
    }
    return FGS_OK;
}

/* End of a RuleBlock: Mamdani needs its implication. */
static fgs_result close_block(parser *ps)
{
    if (ps->sec == SEC_RULES && !ps->block_has_implication) {
        return fail(ps, FGS_ERR_UNSUPPORTED, ps->block_line, "RuleBlock without \"implication: Minimum\"");
    }
    return FGS_OK;
}

static fgs_result parse_line(parser *ps, char *line)
{
    char *tok[MAX_TOKENS], *colon, *key, *rest, *hash;
    char copy[LINE_CHARS];
    int n;
    hash = strchr(line, '#');
    if (hash != NULL) {
        *hash = '\0';
    }
    while (*line != '\0' && isspace((unsigned char)*line)) {
        line++;
    }
    if (*line == '\0') {
        return FGS_OK;
    }
    colon = strchr(line, ':');
    if (colon == NULL) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "expected 'key: value'");
    }
    *colon = '\0';
    key = line;
    n = (int)strlen(key);
    while (n > 0 && isspace((unsigned char)key[n - 1])) {
        key[--n] = '\0';
    }
    rest = colon + 1;
    strcpy(copy, rest);
    n = tokenize(copy, tok, MAX_TOKENS);
    if (n == MAX_TOKENS) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "too many words on one line");
    }
    if (strcmp(key, "description") == 0) {
        return FGS_OK;
    }
    if (strcmp(key, "Engine") == 0 || strcmp(key, "InputVariable") == 0 || strcmp(key, "OutputVariable") == 0 ||
        strcmp(key, "RuleBlock") == 0) {
        fgs_result rc = close_block(ps);
        if (rc != FGS_OK) {
            return rc;
        }
        if (strcmp(key, "Engine") == 0) {
            if (ps->have_engine || ps->sec != SEC_NONE) {
                return fail(ps, FGS_ERR_PROTO, ps->line, "Engine: must come first, once");
            }
            ps->have_engine = true;
            ps->sec = SEC_ENGINE;
            snprintf(ps->info.name, sizeof ps->info.name, "%s", n > 0 ? tok[0] : "");
        } else if (strcmp(key, "RuleBlock") == 0) {
            if (ps->blocks == MAX_BLOCKS) {
                return fail(ps, FGS_ERR_FULL, ps->line, "more than %d RuleBlocks", MAX_BLOCKS);
            }
            ps->blocks++;
            ps->sec = SEC_RULES;
            ps->block_has_implication = false;
            ps->block_line = ps->line;
        } else {
            pvar *v;
            if (n != 1) {
                return fail(ps, FGS_ERR_PROTO, ps->line, "%s takes one name", key);
            }
            if (ps->nvars >= FGS_FUZZY_MAX_VARS) {
                return fail(ps, FGS_ERR_FULL, ps->line, "more than %d variables (FGS_FUZZY_MAX_VARS)",
                            FGS_FUZZY_MAX_VARS);
            }
            v = &ps->vars[ps->nvars];
            memset(v, 0, sizeof *v);
            rc = take_name(ps, tok[0], v->name);
            if (rc != FGS_OK) {
                return rc;
            }
            if (find_var(ps, v->name) >= 0) {
                return fail(ps, FGS_ERR_PROTO, ps->line, "variable '%s' defined twice", v->name);
            }
            v->is_output = strcmp(key, "OutputVariable") == 0;
            v->line = ps->line;
            v->resolution = FGS_FUZZY_DEFAULT_RESOLUTION;
            ps->nvars++;
            ps->sec = v->is_output ? SEC_OUTPUT : SEC_INPUT;
        }
        return FGS_OK;
    }
    switch (ps->sec) {
    case SEC_INPUT:
    case SEC_OUTPUT:
        return variable_key(ps, &ps->vars[ps->nvars - 1], key, tok, n);
    case SEC_RULES:
        return rules_key(ps, key, tok, n, rest);
    case SEC_ENGINE:
        return fail(ps, FGS_ERR_PROTO, ps->line, "unknown Engine key '%s'", key);
    default:
        return fail(ps, FGS_ERR_PROTO, ps->line, "'%s' outside any Engine, variable or RuleBlock", key);
    }
}

/* ---- rules ------------------------------------------------------------------ */
static bool is_hedge(const char *s)
{
    static const char *const hedges[] = { "not", "very", "somewhat", "seldom", "extremely", "any" };
    size_t i;
    for (i = 0; i < sizeof hedges / sizeof hedges[0]; i++) {
        if (strcmp(s, hedges[i]) == 0) {
            return true;
        }
    }
    return false;
}

/* "VAR is TERM" at tok[*i]; advances *i. */
static fgs_result proposition(parser *ps, char **tok, int n, int *i, bool output, int *var, int *term)
{
    int k;
    const pvar *v;
    if (*i + 2 >= n) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "rule ends inside a proposition");
    }
    *var = find_var(ps, tok[*i]);
    if (*var < 0) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "unknown variable '%s'", tok[*i]);
    }
    v = &ps->vars[*var];
    if (v->is_output != output) {
        return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "%s variable '%s' on the %s side of a rule",
                    v->is_output ? "output" : "input", v->name, output ? "then" : "if");
    }
    if (strcmp(tok[*i + 1], "is") != 0) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "expected 'is' after '%s'", tok[*i]);
    }
    if (is_hedge(tok[*i + 2])) {
        return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "hedge '%s' is not supported", tok[*i + 2]);
    }
    for (k = 0; k < v->nterms; k++) {
        if (strcmp(v->terms[k].name, tok[*i + 2]) == 0) {
            break;
        }
    }
    if (k == v->nterms) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "'%s' is not a term of %s", tok[*i + 2], v->name);
    }
    *term = k;
    *i += 3;
    return FGS_OK;
}

/* Adds the rule's consequents as one engine rule each. */
static fgs_result parse_rule(parser *ps, fgs_fuzzy *f, const prule *r)
{
    char copy[LINE_CHARS];
    char *tok[MAX_TOKENS];
    int8_t ante[FGS_FUZZY_MAX_VARS];
    int n, i = 1, k, var, term, props = 0;
    fgs_result rc;
    ps->line = r->line;
    strcpy(copy, r->text);
    n = tokenize(copy, tok, MAX_TOKENS);
    for (k = 0; k < n; k++) {
        if (strchr(tok[k], '(') != NULL || strchr(tok[k], ')') != NULL) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "parentheses in rules are not supported");
        }
        if (strcmp(tok[k], "or") == 0) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "'or' in rules is not supported (fgslam: and)");
        }
    }
    if (n < 1 || strcmp(tok[0], "if") != 0) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "a rule starts with 'if'");
    }
    for (k = 0; k < FGS_FUZZY_MAX_VARS; k++) {
        ante[k] = -1;
    }
    for (;;) {
        rc = proposition(ps, tok, n, &i, false, &var, &term);
        if (rc != FGS_OK) {
            return rc;
        }
        if (ante[var] >= 0) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "'%s' appears twice in one antecedent", tok[i - 3]);
        }
        ante[var] = (int8_t)term;
        props++;
        if (i < n && strcmp(tok[i], "and") == 0) {
            i++;
            continue;
        }
        break;
    }
    if (i >= n || strcmp(tok[i], "then") != 0) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "expected 'then'%s%s", i < n ? " instead of " : "",
                    i < n ? tok[i] : "");
    }
    if (props > 1 && ps->conj_none[r->block]) {
        return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "rule uses 'and' but its RuleBlock says conjunction: none");
    }
    i++;
    for (;;) {
        rc = proposition(ps, tok, n, &i, true, &var, &term);
        if (rc != FGS_OK) {
            return rc;
        }
        rc = fgs_fuzzy_add_rule(f, ante, (uint8_t)ps->nvars, (uint8_t)var, (uint8_t)term, NULL);
        if (rc == FGS_ERR_FULL) {
            return fail(ps, rc, ps->line, "more than %d rules (FGS_FUZZY_MAX_RULES; one per consequent)",
                        FGS_FUZZY_MAX_RULES);
        }
        if (rc != FGS_OK) {
            return fail(ps, FGS_ERR_PROTO, ps->line, "rule refused by the engine");
        }
        if (i < n && strcmp(tok[i], "and") == 0) {
            i++;
            continue;
        }
        break;
    }
    if (i < n && strcmp(tok[i], "with") == 0) {
        double w;
        if (i + 2 != n || !parse_number(tok[i + 1], &w)) {
            return fail(ps, FGS_ERR_PROTO, ps->line, "'with' takes one number at the end of the rule");
        }
        if (w != 1.0) {
            return fail(ps, FGS_ERR_UNSUPPORTED, ps->line, "rule weight %s is not supported (fgslam: 1)", tok[i + 1]);
        }
        i += 2;
    }
    if (i != n) {
        return fail(ps, FGS_ERR_PROTO, ps->line, "unexpected '%s'", tok[i]);
    }
    return FGS_OK;
}

/* ---- building the engine ---------------------------------------------------- */
static fgs_result build(parser *ps, fgs_fuzzy *f)
{
    uint8_t v, t;
    size_t r;
    fgs_result rc;
    fgs_fuzzy_init(f);
    for (v = 0; v < ps->nvars; v++) {
        const pvar *pv = &ps->vars[v];
        if (!pv->have_range) {
            return fail(ps, FGS_ERR_PROTO, pv->line, "%s has no range", pv->name);
        }
        if (pv->is_output && !pv->have_defuzz) {
            return fail(ps, FGS_ERR_UNSUPPORTED, pv->line, "%s has no defuzzifier (fgslam: Centroid)", pv->name);
        }
        rc = pv->is_output ? fgs_fuzzy_add_output(f, pv->name, FGS_FROM_DOUBLE(pv->min), FGS_FROM_DOUBLE(pv->max), NULL)
                           : fgs_fuzzy_add_input(f, pv->name, FGS_FROM_DOUBLE(pv->min), FGS_FROM_DOUBLE(pv->max), NULL);
        if (rc != FGS_OK) {
            return fail(ps, FGS_ERR_UNSUPPORTED, pv->range_line, "range %g %g does not fit fgs_real", pv->min, pv->max);
        }
        for (t = 0; t < pv->nterms; t++) {
            const pterm *pt = &pv->terms[t];
            fgs_real p[4];
            int i;
            for (i = 0; i < 4; i++) {
                p[i] = FGS_FROM_DOUBLE(pt->p[i]);
            }
            if (fgs_fuzzy_add_term(f, v, pt->name, pt->shape, p, NULL) != FGS_OK) {
                return fail(ps, FGS_ERR_UNSUPPORTED, pt->line, "term %s does not fit fgs_real (width 0 after rounding?)",
                            pt->name);
            }
        }
        if (pv->is_output) {
            (void)fgs_fuzzy_set_resolution(f, v, pv->resolution); /* checked while parsing */
            if (pv->have_default && !pv->default_nan &&
                fgs_fuzzy_set_default(f, v, FGS_FROM_DOUBLE(pv->def)) != FGS_OK) {
                return fail(ps, FGS_ERR_UNSUPPORTED, pv->line, "default of %s does not fit fgs_real", pv->name);
            }
            ps->info.default_nan[v] = pv->default_nan;
        }
    }
    for (r = 0; r < ps->nrules; r++) {
        rc = parse_rule(ps, f, &ps->rules[r]);
        if (rc != FGS_OK) {
            return rc;
        }
    }
    return FGS_OK;
}

fgs_result fgs_fll_parse(const char *text, size_t len, fgs_fuzzy *out, fgs_fll_info *info, char *err,
                         size_t errlen)
{
    parser *ps;
    fgs_fuzzy *tmp;
    fgs_result rc = FGS_OK;
    size_t pos = 0, i;
    if (err != NULL && errlen > 0) {
        err[0] = '\0';
    }
    if (text == NULL || out == NULL) {
        return FGS_ERR_ARG;
    }
    ps = calloc(1, sizeof *ps);
    tmp = malloc(sizeof *tmp);
    if (ps == NULL || tmp == NULL) {
        free(ps);
        free(tmp);
        if (err != NULL && errlen > 0) {
            snprintf(err, errlen, "out of memory");
        }
        return FGS_ERR_FULL;
    }
    ps->err = err;
    ps->errlen = errlen;
    while (rc == FGS_OK && pos < len) {
        char line[LINE_CHARS];
        size_t n = 0;
        ps->line++;
        while (pos < len && text[pos] != '\n') {
            if (n + 1 >= sizeof line) {
                rc = fail(ps, FGS_ERR_PROTO, ps->line, "line longer than %d characters", LINE_CHARS - 1);
                break;
            }
            if (text[pos] == '\0') {
                rc = fail(ps, FGS_ERR_PROTO, ps->line, "NUL byte in the text");
                break;
            }
            line[n++] = text[pos++];
        }
        pos++; /* the newline */
        if (rc != FGS_OK) {
            break;
        }
        if (n > 0 && line[n - 1] == '\r') {
            n--;
        }
        line[n] = '\0';
        rc = parse_line(ps, line);
    }
    if (rc == FGS_OK) {
        rc = close_block(ps);
    }
    if (rc == FGS_OK && ps->nvars == 0) {
        rc = fail(ps, FGS_ERR_PROTO, 0, "no variables");
    }
    if (rc == FGS_OK) {
        rc = build(ps, tmp);
    }
    if (rc == FGS_OK) {
        *out = *tmp;
        if (info != NULL) {
            *info = ps->info;
        }
    }
    for (i = 0; i < ps->nrules; i++) {
        free(ps->rules[i].text);
    }
    free(ps->rules);
    free(ps);
    free(tmp);
    return rc;
}

fgs_result fgs_fll_read_file(const char *path, fgs_fuzzy *out, fgs_fll_info *info, char *err, size_t errlen)
{
    FILE *f;
    char *text = NULL;
    size_t len = 0, cap = 0;
    fgs_result rc;
    char msg[FGS_FLL_ERROR_CHARS];
    if (path == NULL || out == NULL) {
        return FGS_ERR_ARG;
    }
    f = fopen(path, "rb");
    if (f == NULL) {
        if (err != NULL && errlen > 0) {
            snprintf(err, errlen, "%s: %s", path, strerror(errno));
        }
        return FGS_ERR_IO;
    }
    for (;;) {
        size_t got;
        if (len == cap) {
            char *bigger = realloc(text, cap != 0 ? 2 * cap : 16384);
            if (bigger == NULL) {
                free(text);
                fclose(f);
                if (err != NULL && errlen > 0) {
                    snprintf(err, errlen, "%s: out of memory", path);
                }
                return FGS_ERR_FULL;
            }
            text = bigger;
            cap = cap != 0 ? 2 * cap : 16384;
        }
        got = fread(text + len, 1, cap - len, f);
        len += got;
        if (got == 0) {
            break;
        }
    }
    if (ferror(f)) {
        fclose(f);
        free(text);
        if (err != NULL && errlen > 0) {
            snprintf(err, errlen, "%s: read error", path);
        }
        return FGS_ERR_IO;
    }
    fclose(f);
    rc = fgs_fll_parse(text, len, out, info, msg, sizeof msg);
    free(text);
    if (rc != FGS_OK && err != NULL && errlen > 0) {
        snprintf(err, errlen, "%s: %s", path, msg);
    }
    return rc;
}

/* ---- writers ---------------------------------------------------------------- */
typedef struct sink {
    char *buf;
    size_t cap;
    size_t len;
} sink;

static void put(sink *s, const char *fmt, ...)
{
    va_list ap;
    int n;
    char *dst = NULL;
    size_t room = 0;
    if (s->buf != NULL && s->len < s->cap) {
        dst = s->buf + s->len;
        room = s->cap - s->len;
    }
    va_start(ap, fmt);
    n = vsnprintf(dst, room, fmt, ap);
    va_end(ap);
    if (n > 0) {
        s->len += (size_t)n;
    }
}

static fgs_result finish(const sink *s, char *buf, size_t cap, size_t *len)
{
    if (len == NULL) {
        return FGS_ERR_ARG;
    }
    if (buf != NULL && s->len + 1 > cap) {
        return FGS_ERR_SIZE;
    }
    *len = s->len;
    return FGS_OK;
}

static bool sink_args_ok(char *buf, size_t cap, size_t *len) { return len != NULL && (buf != NULL || cap == 0); }

static const char *shape_fll(const fgs_fuzzy_term *t, char *out, size_t n)
{
    char a[FGS_FLL_REAL_CHARS], b[FGS_FLL_REAL_CHARS], c[FGS_FLL_REAL_CHARS], d[FGS_FLL_REAL_CHARS];
    fgs_fll_format_real(t->params[0], a);
    fgs_fll_format_real(t->params[1], b);
    fgs_fll_format_real(t->params[2], c);
    fgs_fll_format_real(t->params[3], d);
    switch (t->shape) {
    case FGS_FUZZY_TRIANGLE: snprintf(out, n, "Triangle %s %s %s", a, b, c); break;
    case FGS_FUZZY_TRAPEZOID: snprintf(out, n, "Trapezoid %s %s %s %s", a, b, c, d); break;
    case FGS_FUZZY_SHOULDER_LEFT: snprintf(out, n, "Ramp %s %s", b, a); break;
    default: snprintf(out, n, "Ramp %s %s", a, b); break;
    }
    return out;
}

fgs_result fgs_fll_write(const fgs_fuzzy *f, const fgs_fll_info *info, char *buf, size_t cap, size_t *len)
{
    sink s;
    uint8_t v, t;
    uint16_t r;
    char x[FGS_FLL_REAL_CHARS], y[FGS_FLL_REAL_CHARS], shape[4 * FGS_FLL_REAL_CHARS + 16];
    bool multi = false;
    if (f == NULL || !sink_args_ok(buf, cap, len)) {
        return FGS_ERR_ARG;
    }
    s.buf = buf;
    s.cap = cap;
    s.len = 0;
    put(&s, "Engine: %s\n", info != NULL && info->name[0] != '\0' ? info->name : "fgslam");
    for (v = 0; v < f->var_count; v++) {
        const fgs_fuzzy_var *var = &f->vars[v];
        put(&s, "%s: %s\n", var->is_output ? "OutputVariable" : "InputVariable", var->name);
        put(&s, "  enabled: true\n");
        put(&s, "  range: %s %s\n", fgs_fll_format_real(var->min, x), fgs_fll_format_real(var->max, y));
        /* fgslam clamps inputs; an output's centroid stays in range anyway */
        put(&s, "  lock-range: %s\n", var->is_output ? "false" : "true");
        if (var->is_output) {
            put(&s, "  aggregation: Maximum\n");
            put(&s, "  defuzzifier: Centroid %u\n", (unsigned)var->resolution);
            put(&s, "  default: %s\n",
                info != NULL && info->default_nan[v] ? "nan" : fgs_fll_format_real(var->default_value, x));
            put(&s, "  lock-previous: false\n");
        }
        for (t = 0; t < var->term_count; t++) {
            put(&s, "  term: %s %s\n", var->terms[t].name, shape_fll(&var->terms[t], shape, sizeof shape));
        }
    }
    for (r = 0; r < f->rule_count && !multi; r++) {
        int k = 0;
        for (v = 0; v < f->var_count; v++) {
            k += f->rules[r].antecedent[v] >= 0;
        }
        multi = k > 1;
    }
    put(&s, "RuleBlock: rules\n  enabled: true\n  conjunction: %s\n  disjunction: none\n"
            "  implication: Minimum\n  activation: General\n", multi ? "Minimum" : "none");
    for (r = 0; r < f->rule_count; r++) {
        const fgs_fuzzy_rule *rule = &f->rules[r];
        bool first = true;
        put(&s, "  rule: if");
        for (v = 0; v < f->var_count; v++) {
            if (rule->antecedent[v] >= 0) {
                put(&s, "%s %s is %s", first ? "" : " and", f->vars[v].name,
                    f->vars[v].terms[rule->antecedent[v]].name);
                first = false;
            }
        }
        put(&s, " then %s is %s\n", f->vars[rule->output].name, f->vars[rule->output].terms[rule->output_term].name);
    }
    return finish(&s, buf, cap, len);
}

static const char *shape_c(fgs_fuzzy_shape s)
{
    switch (s) {
    case FGS_FUZZY_TRIANGLE: return "FGS_FUZZY_TRIANGLE";
    case FGS_FUZZY_TRAPEZOID: return "FGS_FUZZY_TRAPEZOID";
    case FGS_FUZZY_SHOULDER_LEFT: return "FGS_FUZZY_SHOULDER_LEFT";
    default: return "FGS_FUZZY_SHOULDER_RIGHT";
    }
}

/* FGS_R(x) for both builds; 0 stays 0. */
static const char *c_real(fgs_real v, char *out)
{
    char num[FGS_FLL_REAL_CHARS];
    fgs_fll_format_real(v, num);
    if (strcmp(num, "0") == 0) {
        strcpy(out, "0");
    } else {
        snprintf(out, FGS_FLL_REAL_CHARS + 8, "FGS_R(%s)", num);
    }
    return out;
}

fgs_result fgs_fll_write_c(const fgs_fuzzy *f, const char *symbol, const char *source, char *buf, size_t cap,
                           size_t *len)
{
    sink s;
    uint8_t v, t;
    uint16_t r;
    char p[4][FGS_FLL_REAL_CHARS + 8];
    if (f == NULL || symbol == NULL || !ident_ok(symbol) || !sink_args_ok(buf, cap, len)) {
        return FGS_ERR_ARG;
    }
    s.buf = buf;
    s.cap = cap;
    s.len = 0;
    put(&s, "/* Generated by fgslam-fis compile%s%s: do not edit; regenerate from the FLL.\n", source ? " from " : "",
        source ? source : "");
    put(&s, " * %u variables, %u rules. Use:\n", (unsigned)f->var_count, (unsigned)f->rule_count);
    put(&s, " *   extern const fgs_fuzzy_def %s;\n", symbol);
    put(&s, " *   fgs_predictor_load(fgs_slam_predictor(&slam), &%s);   (a Fuzzy Predictor model)\n", symbol);
    put(&s, " *   static fgs_fuzzy engine; fgs_fuzzy_load(&engine, &%s);   (any engine) */\n", symbol);
    put(&s, "#include \"fgslam/fuzzy.h\"\n\n");
    for (v = 0; v < f->var_count; v++) {
        const fgs_fuzzy_var *var = &f->vars[v];
        if (var->term_count == 0) {
            continue;
        }
        put(&s, "static const fgs_fuzzy_term_def %s_terms_%u[%u] = {\n", symbol, (unsigned)v, (unsigned)var->term_count);
        for (t = 0; t < var->term_count; t++) {
            const fgs_fuzzy_term *term = &var->terms[t];
            int i;
            for (i = 0; i < 4; i++) {
                c_real(term->params[i], p[i]);
            }
            put(&s, "    { \"%s\", %s, { %s, %s, %s, %s } },\n", term->name, shape_c(term->shape), p[0], p[1], p[2], p[3]);
        }
        put(&s, "};\n");
    }
    put(&s, "\nstatic const fgs_fuzzy_var_def %s_vars[%u] = {\n", symbol, f->var_count > 0 ? (unsigned)f->var_count : 1u);
    for (v = 0; v < f->var_count; v++) {
        const fgs_fuzzy_var *var = &f->vars[v];
        char terms[64];
        if (var->term_count > 0) {
            snprintf(terms, sizeof terms, "%s_terms_%u", symbol, (unsigned)v);
        } else {
            strcpy(terms, "0");
        }
        put(&s, "    { \"%s\", %s, %s, %s, %s, %u, %u, %s },\n", var->name, var->is_output ? "true" : "false",
            c_real(var->min, p[0]), c_real(var->max, p[1]), var->is_output ? c_real(var->default_value, p[2]) : "0",
            var->is_output ? (unsigned)var->resolution : 0u, (unsigned)var->term_count, terms);
    }
    put(&s, "};\n");
    if (f->rule_count > 0) {
        put(&s, "\n/* per rule: the term of each variable, -1 absent */\n");
        put(&s, "static const int8_t %s_antecedents[%u] = {\n", symbol, (unsigned)f->rule_count * f->var_count);
        for (r = 0; r < f->rule_count; r++) {
            put(&s, "   ");
            for (v = 0; v < f->var_count; v++) {
                put(&s, " %d,", (int)f->rules[r].antecedent[v]);
            }
            put(&s, "\n");
        }
        put(&s, "};\n\n/* per rule: output variable, its term */\n");
        put(&s, "static const uint8_t %s_consequents[%u] = {\n", symbol, 2u * f->rule_count);
        for (r = 0; r < f->rule_count; r++) {
            put(&s, "    %u, %u,\n", (unsigned)f->rules[r].output, (unsigned)f->rules[r].output_term);
        }
        put(&s, "};\n");
    }
    put(&s, "\nextern const fgs_fuzzy_def %s;\n", symbol);
    put(&s, "const fgs_fuzzy_def %s = { %u, %s_vars, %u, ", symbol, (unsigned)f->var_count, symbol,
        (unsigned)f->rule_count);
    if (f->rule_count > 0) {
        put(&s, "%s_antecedents, %s_consequents };\n", symbol, symbol);
    } else {
        put(&s, "0, 0 };\n");
    }
    return finish(&s, buf, cap, len);
}
