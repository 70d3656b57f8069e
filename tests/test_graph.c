/* Pose graph: spreading a loop's error and relaxing several loops. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include "fgslam/graph.h"

#define NODES 2048
static fgs_graph_nodes nodes;
static fgs_graph graph;
static fgs_pose truth[NODES];
static uint8_t node_mem[NODES * 48 + 64];

/* A walk of n nodes: straight steps, turning `turn` rad every `every` nodes.
 * The chain measurements are exact; the node estimates carry a heading
 * drift of `drift` rad per step, as a registration that slowly turns. */
static void make_walk(int n, double step, double turn, int every, double drift)
{
    int i;
    fgs_pose est = {0, 0, 0};
    truth[0] = est;
    assert_int_equal(fgs_graph_nodes_init(&nodes, node_mem, sizeof node_mem, NODES), FGS_OK);
    nodes.count = (uint32_t)n;
    for (i = 0; i < n; i++) nodes.id[i] = 100 + (uint32_t)i;
    nodes.pose[0] = est;
    nodes.path_m[0] = 0;
    for (i = 1; i < n; i++) {
        fgs_pose z, zd;
        z.x = FGS_FROM_DOUBLE(step);
        z.y = 0;
        z.theta = FGS_FROM_DOUBLE(i % every == 0 ? turn : 0.0);
        fgs_pose_compose(&truth[i - 1], &z, &truth[i]);
        nodes.chain[i] = z;
        zd = z;
        zd.theta += FGS_FROM_DOUBLE(drift);
        fgs_pose_compose(&nodes.pose[i - 1], &zd, &nodes.pose[i]);
        nodes.path_m[i] = nodes.path_m[i - 1] + FGS_FROM_DOUBLE(step);
    }
    fgs_graph_init(&graph);
}

static double max_err(void)
{
    double m = 0;
    int i;
    for (i = 0; i < (int)nodes.count; i++) {
        double e = hypot(FGS_TO_DOUBLE(nodes.pose[i].x - truth[i].x), FGS_TO_DOUBLE(nodes.pose[i].y - truth[i].y));
        if (e > m) m = e;
    }
    return m;
}

static void test_spreading_closes_a_square_loop(void **state)
{
    double before, after;
    fgs_pose z;
    (void)state;
    /* 40 nodes of 0.5 m: a 5 x 5 m square, back at the start */
    make_walk(41, 0.5, 1.5707963, 10, 0.01);
    before = max_err();
    assert_true(before > 1.0);
    fgs_pose_between(&truth[0], &truth[40], &z); /* the loop edge: back at node 0 */
    assert_int_equal(fgs_graph_add(&graph, 100, 140, &z, FGS_I(2)), FGS_OK);
    fgs_graph_distribute(&nodes, 0, 40, &truth[40]);
    after = max_err();
    assert_float_equal(FGS_TO_DOUBLE(nodes.pose[40].x), FGS_TO_DOUBLE(truth[40].x), 1e-3);
    assert_float_equal(FGS_TO_DOUBLE(nodes.pose[40].y), FGS_TO_DOUBLE(truth[40].y), 1e-3);
    assert_true(after < before / 4);
    /* sweeps keep it closed and do not undo the spread */
    {
        int k;
        fgs_graph_resolve(&nodes, &graph);
        for (k = 0; k < 20; k++) fgs_graph_sweep(&nodes, &graph);
    }
    assert_true(max_err() < before / 4);
}

static void test_sweeps_alone_pull_towards_the_loop(void **state)
{
    double before;
    fgs_pose z;
    int k;
    (void)state;
    make_walk(41, 0.5, 1.5707963, 10, 0.01);
    before = hypot(FGS_TO_DOUBLE(nodes.pose[40].x - truth[40].x), FGS_TO_DOUBLE(nodes.pose[40].y - truth[40].y));
    fgs_pose_between(&truth[0], &truth[40], &z);
    fgs_graph_add(&graph, 100, 140, &z, FGS_I(2));
    fgs_graph_resolve(&nodes, &graph);
    for (k = 0; k < 200; k++) fgs_graph_sweep(&nodes, &graph);
    assert_true(hypot(FGS_TO_DOUBLE(nodes.pose[40].x - truth[40].x), FGS_TO_DOUBLE(nodes.pose[40].y - truth[40].y)) <
                before / 2);
}

static void test_figure_eight_two_loops_both_close(void **state)
{
    /* two squares sharing node 0: left loop 0..40, right loop 40..80 (turning the other way) */
    int i;
    fgs_pose z1, z2, est;
    double res1, res2;
    (void)state;
    make_walk(41, 0.5, 1.5707963, 10, 0.01);
    fgs_pose_between(&truth[0], &truth[40], &z1);
    fgs_graph_add(&graph, 100, 140, &z1, FGS_I(2));
    fgs_graph_distribute(&nodes, 0, 40, &truth[40]); /* the first loop, closed when found */
    nodes.count = 81;
    est = nodes.pose[40];
    for (i = 41; i < 81; i++) {
        fgs_pose z, zd;
        z.x = FGS_R(0.5);
        z.y = 0;
        z.theta = FGS_FROM_DOUBLE(i % 10 == 0 ? -1.5707963 : 0.0);
        fgs_pose_compose(&truth[i - 1], &z, &truth[i]);
        nodes.chain[i] = z;
        zd = z;
        zd.theta += FGS_R(0.01);
        fgs_pose_compose(&est, &zd, &est);
        nodes.pose[i] = est;
        nodes.path_m[i] = nodes.path_m[i - 1] + FGS_R(0.5);
    }
    fgs_pose_between(&truth[0], &truth[80], &z2);
    fgs_graph_add(&graph, 100, 180, &z2, FGS_I(2));
    {
        /* the second, spread over the path since node 40 (held by the first) */
        fgs_pose target;
        fgs_pose_compose(&nodes.pose[0], &z2, &target);
        fgs_graph_distribute(&nodes, 40, 80, &target);
    }
    fgs_graph_resolve(&nodes, &graph);
    for (i = 0; i < 50; i++) fgs_graph_sweep(&nodes, &graph);
    res1 = hypot(FGS_TO_DOUBLE(nodes.pose[40].x - truth[40].x), FGS_TO_DOUBLE(nodes.pose[40].y - truth[40].y));
    res2 = hypot(FGS_TO_DOUBLE(nodes.pose[80].x - truth[80].x), FGS_TO_DOUBLE(nodes.pose[80].y - truth[80].y));
    print_message("figure eight: residuals %.3f %.3f, worst node %.3f\n", res1, res2, max_err());
    assert_true(res1 < 0.3);
    assert_true(res2 < 0.3);
    assert_true(max_err() < 0.6);
}

static void test_edge_capacity_drops_the_oldest(void **state)
{
    fgs_pose z = {0, 0, 0};
    int i;
    (void)state;
    fgs_graph_init(&graph);
    for (i = 0; i < FGS_GRAPH_MAX_EDGES; i++) {
        assert_int_equal(fgs_graph_add(&graph, (uint32_t)i, (uint32_t)i + 1, &z, FGS_ONE), FGS_OK);
    }
    assert_int_equal(fgs_graph_add(&graph, 7000, 7001, &z, FGS_ONE), FGS_ERR_FULL);
    assert_int_equal(graph.count, FGS_GRAPH_MAX_EDGES);
    assert_int_equal(graph.edge[0].a, 1);
    assert_int_equal(graph.edge[graph.count - 1].a, 7000);
    assert_int_equal(fgs_graph_add(&graph, 5, 5, &z, FGS_ONE), FGS_ERR_ARG);
}

static void assert_pose_near(const fgs_pose *a, const fgs_pose *b)
{
    assert_float_equal(FGS_TO_DOUBLE(a->x), FGS_TO_DOUBLE(b->x), 1e-3);
    assert_float_equal(FGS_TO_DOUBLE(a->y), FGS_TO_DOUBLE(b->y), 1e-3);
    assert_float_equal(FGS_TO_DOUBLE(a->theta), FGS_TO_DOUBLE(b->theta), 1e-3);
}

/* A thinned keyframe's edges move to its successor and still say the same
 * about the poses; an edge to the successor itself goes. */
static void test_reanchor_moves_edges_to_the_successor(void **state)
{
    fgs_pose p[4] = {{0, 0, 0}, {FGS_R(1.0), FGS_R(0.5), FGS_R(0.3)}, {FGS_R(1.6), FGS_R(1.2), FGS_R(0.7)},
                     {FGS_R(-2.0), FGS_R(3.0), FGS_R(-1.0)}};
    uint32_t id[4] = {10, 11, 12, 30};
    fgs_pose z, rel, want;
    (void)state;
    fgs_graph_init(&graph);
    fgs_pose_between(&p[0], &p[1], &z);
    fgs_graph_add(&graph, id[0], id[1], &z, FGS_ONE); /* ends at the removed one */
    fgs_pose_between(&p[1], &p[3], &z);
    fgs_graph_add(&graph, id[1], id[3], &z, FGS_ONE); /* starts there */
    fgs_pose_between(&p[1], &p[2], &z);
    fgs_graph_add(&graph, id[1], id[2], &z, FGS_ONE); /* joins it to its successor */
    fgs_pose_between(&p[1], &p[2], &rel);
    fgs_graph_reanchor(&graph, id[1], id[2], &rel);
    assert_int_equal(graph.count, 2);
    assert_int_equal(graph.edge[0].a, id[0]);
    assert_int_equal(graph.edge[0].b, id[2]);
    fgs_pose_between(&p[0], &p[2], &want);
    assert_pose_near(&graph.edge[0].z, &want);
    assert_int_equal(graph.edge[1].a, id[2]);
    assert_int_equal(graph.edge[1].b, id[3]);
    fgs_pose_between(&p[2], &p[3], &want);
    assert_pose_near(&graph.edge[1].z, &want);
}

/* A run-long graph: 5000 nodes in a long loop with drift, one loop edge;
 * the sweeps see every node (adjacency, not the last N). */
static void test_thousands_of_nodes_relax(void **state)
{
    static uint8_t big_mem[5000 * 48 + 64];
    static fgs_pose big_truth[5000];
    fgs_graph_nodes big;
    fgs_pose z, est = {0, 0, 0};
    double before, after;
    int i, k, n = 5000;
    (void)state;
    assert_int_equal(fgs_graph_nodes_init(&big, big_mem, sizeof big_mem, 5000), FGS_OK);
    assert_int_equal(fgs_graph_nodes_init(&big, big_mem, fgs_graph_nodes_bytes(5000) - 1, 5000), FGS_ERR_SIZE);
    big.count = (uint32_t)n;
    big_truth[0] = est;
    for (i = 0; i < n; i++) {
        fgs_pose step = {FGS_R(0.5), 0, FGS_FROM_DOUBLE(2.0 * 3.14159265 / n)}, drifted = step;
        big.id[i] = (uint32_t)(3 * i + 1);
        if (i == 0) {
            big.pose[0] = est;
            big.path_m[0] = 0;
            continue;
        }
        fgs_pose_compose(&big_truth[i - 1], &step, &big_truth[i]);
        big.chain[i] = step;
        drifted.theta += FGS_R(0.0002);
        fgs_pose_compose(&est, &drifted, &est);
        big.pose[i] = est;
        big.path_m[i] = big.path_m[i - 1] + FGS_R(0.5);
    }
    fgs_graph_init(&graph);
    fgs_pose_between(&big_truth[0], &big_truth[n - 1], &z);
    fgs_graph_add(&graph, big.id[0], big.id[n - 1], &z, FGS_I(2));
    before = hypot(FGS_TO_DOUBLE(big.pose[n - 1].x - big_truth[n - 1].x),
                   FGS_TO_DOUBLE(big.pose[n - 1].y - big_truth[n - 1].y));
    fgs_graph_resolve(&big, &graph);
    assert_int_equal(graph.edge[0].ia, 0);
    assert_int_equal(graph.edge[0].ib, (uint32_t)n - 1);
    assert_int_equal(fgs_graph_node(&big, 3 * 17 + 1), 17);
    assert_int_equal(fgs_graph_node(&big, 3 * 17 + 2), FGS_GRAPH_NONE);
    {
        fgs_pose target;
        fgs_pose_compose(&big.pose[0], &z, &target);
        fgs_graph_distribute(&big, 0, (uint32_t)n - 1, &target);
    }
    for (k = 0; k < 10; k++) fgs_graph_sweep(&big, &graph);
    after = hypot(FGS_TO_DOUBLE(big.pose[n - 1].x - big_truth[n - 1].x),
                  FGS_TO_DOUBLE(big.pose[n - 1].y - big_truth[n - 1].y));
    print_message("5000 nodes: end error %.2f m -> %.3f m\n", before, after);
    assert_true(before > 20.0);
    assert_true(after < 0.5);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_spreading_closes_a_square_loop),
        cmocka_unit_test(test_reanchor_moves_edges_to_the_successor),
        cmocka_unit_test(test_thousands_of_nodes_relax),
        cmocka_unit_test(test_sweeps_alone_pull_towards_the_loop),
        cmocka_unit_test(test_figure_eight_two_loops_both_close),
        cmocka_unit_test(test_edge_capacity_drops_the_oldest),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
