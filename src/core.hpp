// itd_pin._core: a compiled closed-chain core on Pinocchio's C++ API (declarations).
//
// The same mathematics as the Python reference (itd_pin/model/closures.py,
// itd_pin/dynamics/closed_loop.py, itd_pin/simulation/plant.py), one Python call per
// operation instead of hundreds. The model crosses the boundary as the user's pin.Model
// (its Boost binary archive, loadFromBinary); each loop closure as its two anchors
// (parent joint id, placement in the joint frame) and its kind (3: spherical, 6: fixed).
//
// Translation units (each compiler process under ~2 GB; they build in parallel;
// docs/CORE.md lists the measured peaks):
//   closed_loop.cpp     residuals, Jacobians, drifts, completion, projection, inverse dynamics
//   plant_dynamics.cpp  constraintDynamics
//   plant.cpp           the plant's Runge-Kutta (any explicit tableau) + projection steps, and
//                       simulate()'s closed loop (PD, feed-forward, clip, steps) over samples
//   model_io.cpp        the model's Boost serialization
//   bindings.cpp        the nanobind module (bindings only)
// with checks.hpp (the boundary checks, one helper per kind, and their errors) and bindings.hpp
// (their translation into the package's typed errors, the array types at the boundary), which
// the ITD's module shares.
// The ITD II's kernels are another module, itd_pin.robots.itd2._kernels (src/itd2/).
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include <Eigen/Dense>

#include <memory>

#include "pinocchio/multibody.hpp"

#include "checks.hpp"

namespace itd_pin_core
{
  namespace pin = pinocchio;
  namespace chk = itd_pin_checks;

  using Vec = Eigen::VectorXd;
  using Mat = Eigen::MatrixXd;
  using RowMat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  // index arrays arrive as numpy's default integers (int64): no conversion at the boundary
  using IVec = Eigen::Matrix<std::int64_t, Eigen::Dynamic, 1>;
  using VecRef = Eigen::Ref<const Vec>;
  using IVecRef = Eigen::Ref<const IVec>;
  using RowMatRef = Eigen::Ref<const RowMat>;
  using VecOut = Eigen::Ref<Vec>;       // a caller's contiguous float64 array, written in place
  using RowMatOut = Eigen::Ref<RowMat>; // a caller's C-contiguous float64 matrix

  // model_io.cpp: the model from pin.Model.saveToString (text) or saveToBinary (binary: the
  // bytes of a pinocchio.serialization.StreamBuffer, ~20x faster to write and read)
  void load_model(pin::Model & model, const std::string & data, bool binary = false);

  // pin::log3 of n row-major 3 x 3 rotations R (n, 3, 3) into out (n, 3): what Python's
  // pin.log3 computes, matrix by matrix, in one call (closed_loop.cpp).
  void log3_batch(const double * R, std::int64_t n, double * out);

  struct Loop
  {
    int size; // 3: spherical (anchor points coincide), 6: fixed (anchor frames coincide)
    pin::JointIndex joint1, joint2;
    pin::SE3 placement1, placement2; // anchors in their parent joint frames
  };

  // Solution of the closed-loop inverse dynamics (see closed_loop.py).
  struct IdResult
  {
    Vec actuator, closure, root, tau;
    double residual = 0.0;
  };

  struct PlantState; // plant_dynamics.cpp: constraint models and settings of constraintDynamics
  struct PlantDeleter
  {
    void operator()(PlantState * p) const; // plant_dynamics.cpp
  };

  class ClosedLoopCore
  {
  public:
    ClosedLoopCore(
      const std::string & model_string,
      const std::vector<int> & sizes,
      const std::vector<int> & joints1,
      const std::vector<Eigen::Matrix4d> & placements1,
      const std::vector<int> & joints2,
      const std::vector<Eigen::Matrix4d> & placements2,
      bool binary = false);
    ClosedLoopCore(const ClosedLoopCore &) = delete;
    ClosedLoopCore & operator=(const ClosedLoopCore &) = delete;

    // One call at a time: the calls share the model's data and work space, and the long ones
    // release the GIL, so a call from a second thread while one runs is refused (CallOrderError)
    // instead of racing it. Every bound entry point holds one for its duration.
    class Busy
    {
    public:
      explicit Busy(ClosedLoopCore & core)
      : core_(core)
      {
        if (core_.busy_.exchange(true))
          throw chk::CallOrderError(
            "this compiled core is running a call in another thread: use one core (one Plant) per thread");
        ++core_.calls_; // the entry's number (the reduced step's cache: take_reduced_cache)
      }
      ~Busy() { core_.busy_.store(false); }
      Busy(const Busy &) = delete;
      Busy & operator=(const Busy &) = delete;

    private:
      ClosedLoopCore & core_;
    };

    const pin::Model & model() const { return model_; }
    int nq() const { return model_.nq; }
    int nv() const { return model_.nv; }
    int n_constraints() const { return nc_; }
    int n_loops() const { return int(loops_.size()); }
    IdResult & scratch() { return scratch_; } // reused result buffers for single calls

    // ------------------------------------------------------ closure kinematics
    // Stacked closure residuals: p1 - p2 (world) per spherical loop, log6(1M2) per fixed loop.
    Vec residual(const VecRef & q);
    // Jacobian (nc, nv) of the residual with respect to the tangent v (closures.py).
    const Mat & jacobian(const VecRef & q);
    // Acceleration-level drift gamma with r'' = J a + gamma.
    Vec drift(const VecRef & q, const VecRef & v);
    // The world placements of `frames` at every row of Q (forwardKinematics, then
    // updateFramePlacement: what Python's pin calls compute), as 4 x 4 homogeneous matrices
    // into out (Q.rows(), frames.size(), 4, 4), row-major. Throws on a frame id out of range.
    void frame_poses(const RowMatRef & Q, const IVecRef & frames, double * out);

    // -------------------------------------------------------- inverse dynamics
    // tau = S_a^T F + J^T lambda + S_r^T w, solved together; result in `out`.
    void inverse_dynamics(
      const VecRef & q, const VecRef & v, const VecRef & a, const IVecRef & actuated,
      const IVecRef & root, IdResult & out);
    std::tuple<RowMat, RowMat, RowMat, RowMat, Vec> inverse_dynamics_batch(
      const RowMatRef & Q, const RowMatRef & V, const RowMatRef & A, const IVecRef & actuated,
      const IVecRef & root);
    // One state, checked (shapes, NaN/inf, index ranges: the argument's name thrown), into the
    // caller's out = [actuator (n_a), closure (n_c), root wrench (n_r or 6), tau (nv), residual];
    // true where the force system is solved to tol x max(1, |tau|).
    bool inverse_dynamics_into(
      const VecRef & q, const VecRef & v, const VecRef & a, const IVecRef & actuated, const IVecRef & root,
      double tol, VecOut out);

    // -------------------------------------------------------------- completion
    // Correct v on the free coordinates so that J v = 0 (closures.complete_velocity); needs
    // the Jacobian at q in jac_. False where the free columns are rank deficient.
    bool complete_velocity_inplace(Vec & v, const IVecRef & free);
    // Correct a so that J a + drift = 0 (closures.complete_acceleration); needs jac_ at q.
    bool complete_acceleration_inplace(
      const VecRef & q, const Vec & v, Vec & a, const IVecRef & free, bool factored = false);
    // complete v and a, then closed-loop inverse dynamics; 0 ok, 1/2 velocity/acceleration
    // completion singular
    // complete v and a at q: 0 ok, 1/2 velocity/acceleration completion singular
    int complete(const VecRef & q, Vec & v, Vec & a, const IVecRef & free);
    int complete_and_solve(
      Vec & v, Vec & a, const VecRef & q, const IVecRef & free, const IVecRef & actuated,
      const IVecRef & root, IdResult & out);
    // complete_and_solve over the rows of Q, V, A (V, A: the known entries in, completed out),
    // the results into the caller's arrays; returns (first singular state, first state whose
    // force system is not solved to tol x max(1, |tau|)), -1 for none (the caller raises the
    // Python path's errors)
    std::tuple<int, int> complete_and_solve_batch_into(
      const RowMatRef & Q, RowMatOut V, RowMatOut A, const IVecRef & free, const IVecRef & actuated,
      const IVecRef & root, RowMatOut act, RowMatOut clo, RowMatOut rw, RowMatOut tau, VecOut res, double tol);

    // -------------------------------------------------------------- projection
    // Gauss-Newton onto the closures with the fixed coordinates held (closures._project).
    bool project(Vec & q, const IVecRef & free, double tol, int max_iter, Vec & res);

    // ------------------------------------------------------------------- plant
    // the integrator: an explicit Runge-Kutta tableau, stage times c (s,) each 0, 1/2 or 1,
    // a (s, s) strictly lower triangular, weights b (s,) over b_denominator (checked)
    static constexpr int max_stages = 16;
    void init_plant(
      int root_joint, const IVecRef & actuated, const VecRef & viscous, const VecRef & coulomb,
      double smoothing, bool friction, double step, double projection_tol, double max_drift,
      double prox_accuracy, double prox_mu, int prox_max_iter, const VecRef & c, const RowMatRef & a,
      const VecRef & b, double b_denominator);
    const Vec & acceleration(const VecRef & q, const VecRef & v, const VecRef & forces, const VecRef & root_acc);
    // a Runge-Kutta stage's (steps()): the same acceleration, J's root columns not formed,
    // a later stage's (not first) from crba on the model without the root (plant_dynamics.cpp)
    const Vec & stage_acceleration(
      const VecRef & q, const VecRef & v, const VecRef & forces, const VecRef & root_acc, bool first);
    // the plant's formulation of the forward dynamics (plant_dynamics.cpp): 0 constraintDynamics
    // (the default, and the oracle), 1 the reduced (Maggi) form; checked, after init_plant
    void set_formulation(int formulation);
    int formulation() const;
    // the reduced formulation's split of the free coordinates (a diagnostic): 0 none chosen
    // yet, 1 global (one dense LU of J_d), 2 loop-local with J_d block diagonal, 3 loop-local
    // with J_d block lower triangular (plant_dynamics.cpp's choose_split)
    int reduced_split() const;
    // whether split 3's loops form a chain and its chain form ran (chain_of_loops; a diagnostic)
    bool reduced_chain() const;
    // whether the model without the root joint is set up for the reduced form's later RK
    // stages' crba (init_fixed_root; the stages on a dense split use it; a diagnostic)
    bool reduced_fixed_root() const;
    // the last closed-loop ID's force solve (a diagnostic): its number of diagonal blocks
    // where the block-triangular branch ran (closed_loop_blocks.cpp), 0 for the dense solve
    int n_force_blocks() const { return force_blocks_ran_; }
    // n steps into Q (n, nq), V (n, nv), res (n); returns (status, steps completed, value)
    std::tuple<int, int, double> steps(
      const VecRef & q0, const VecRef & v0, const VecRef & forces, const RowMatRef & root_q,
      const RowMatRef & root_v, const RowMatRef & root_acc, int n, RowMatOut Q, RowMatOut V, VecOut res);
    // simulate()'s closed loop over samples k0 .. k1 - 1: at each the PD force of the true
    // actuator state, the feed-forward and the clip, then `substeps` steps (plant.cpp says
    // the arrays); returns (status, sample, steps done in it, value), status 0: all done
    std::tuple<int, int, int, double> closed_loop(
      const VecRef & q0, const VecRef & v0, int k0, int k1, int n, int substeps, const RowMatRef & mass,
      const RowMatRef & q_d, const RowMatRef & qd_d, const RowMatRef & ff, double kp, double kd,
      const VecRef & clip, const IVecRef & act_q, const IVecRef & act_v, const RowMatRef & root_q,
      const RowMatRef & root_v, const RowMatRef & root_acc, RowMatOut Q, RowMatOut V, VecOut res,
      RowMatOut F, RowMatOut FPD);

    // ----------------------------------------------------------- boundary checks
    // (once per call, with checks.hpp's helpers: ArgumentError naming the argument,
    // CallOrderError for a plant call before init_plant)
    void check_vector(const VecRef & x, Eigen::Index n, const char * name) const; // size, finite
    void check_indices(const IVecRef & idx, const char * name) const;              // v indices
    // the inverse dynamics' arguments: q (nq), v, a (nv), finite; actuated, root v indices
    void check_dynamics_args(
      const VecRef & q, const VecRef & v, const VecRef & a, const IVecRef & actuated, const IVecRef & root) const;
    // a plant call's: init_plant done, q (nq), v (nv), forces (n_actuated)
    void check_plant_args(
      const VecRef & q, const VecRef & v, const VecRef & forces, const char * forces_name = "forces") const;
    // the root's motion on the half-step grid of n steps: (>= 2 n + 1, 7 / 6 / 6)
    void check_root_grid(const RowMatRef & root_q, const RowMatRef & root_v, const RowMatRef & root_acc, Eigen::Index n) const;

  private:
    void kinematics_after_rnea(); // data.oMi from rnea's liMi, then the joint Jacobians
    void gather_free(const IVecRef & free);
    bool solve_free(const Vec & rhs, bool factored = false);
    Vec residual_after_fk();
    // skip > 0: the 3-D loops' columns of that joint and the joints above it left as they
    // are (the reduced plant's stages, which read the free columns only)
    void fill_jacobian(pin::JointIndex skip = 0);
    // the 3-D loops' free columns from the kinematics of the model without the root joint
    // (map: model_'s joints to its), in the root's frame (the reduced plant's stages)
    void fill_jacobian_from(const pin::Model & m, const pin::Data & d, const std::vector<pin::JointIndex> & map);
    Vec drift_after_fk();
    void solve_forces(IdResult & out, const IVecRef & actuated, const IVecRef & root);
    // J_P^T lambda = tau_P in its block-triangular form (closed_loop_blocks.cpp; issue 24)
    void build_force_blocks(const IVecRef & actuated, const IVecRef & root);
    void solve_force_blocks(IdResult & out, const IVecRef & actuated, const IVecRef & root);
    void theta_rate(const Vec & q0, const Vec & theta, const Vec & v, Vec & rate);
    // plant_dynamics.cpp: the constraint models (loops + the root held to its prescribed motion)
    void init_dynamics(
      int root_joint, const IVecRef & actuated, const VecRef & viscous, const VecRef & coulomb,
      double smoothing, bool friction, double prox_accuracy, double prox_mu, int prox_max_iter);
    void fill_tau(const VecRef & v, const VecRef & forces);
    void init_fixed_root(PlantState & p, int root_joint); // PlantState::fixed (plant_dynamics.cpp)
    // the reduced formulation (plant_dynamics.cpp): its split, J_d's factorisation and solve,
    // the part at q (crba, the Jacobian, N, the reduced mass's Cholesky) and at (q, v)
    bool choose_split(bool local);
    double factor_dependent();
    void solve_dependent(const Mat & rhs, Mat & x);
    // root_columns false: jac_'s root columns zero (a stage, which reads J's free columns
    // only; the velocity completion's J v needs them); fixed_root (with root_columns false):
    // crba on the model without the root where the plant has one (a later stage's)
    void reduced_kinematics(const VecRef & q, bool root_columns = true, bool fixed_root = false);
    const Vec & reduced_acceleration(const VecRef & v, const VecRef & root_acc);
    // the reduced formulation's part at q kept from the last step's velocity completion:
    // mark it there; it serves one first stage at the same q (bit for bit) in the same entry
    // or the next one (no other entry between: calls_), and is dropped when taken (the
    // stage's step may fail after it, the kinematics moved: a retry computes it again)
    void mark_reduced_cache(const Vec & q);
    bool take_reduced_cache(const Vec & q);
    // the velocity completion on the free coordinates, minimum norm, from the reduced form's
    // factorisations at q (after reduced_kinematics; constraintDynamics' steps use
    // complete_velocity_inplace), and M_ff x on crba's sparsity
    bool complete_velocity_reduced(Vec & v);
    template<typename X, typename Y>
    void mass_times(const X & x, Y & y);
    void ensure_mass_pairs();
    // a loop-local split's N block by loop and its products (plant_dynamics.cpp; issue 24)
    void index_split();
    void null_blocks();
    bool factor_groups(const Mat & a, std::vector<Eigen::LLT<Mat>> & llts);
    void solve_groups(const std::vector<Eigen::LLT<Mat>> & llts, Vec & z);
    void reduced_mass_blocks();
    void null_transpose_times(const Vec & x, Vec & z);
    void null_times(const Vec & z, Vec & y);
    bool min_norm_blocks(const Vec & r, Vec & x);
    void jacobian_times(const Vec & x, Vec & out) const;
    bool projection_step_blocks(const Vec & res, Vec & step);
    // project()'s Gauss-Newton, its minimum-norm step solved by a Cholesky of J_f J_f^T where
    // cholesky (the reduced formulation's; the orthogonal decomposition where J_f is rank
    // deficient), by the orthogonal decomposition alone otherwise (project())
    bool project_llt(Vec & q, const IVecRef & free, double tol, int max_iter, Vec & res, bool cholesky = true);
    template<typename RowQ, typename RowV>
    void set_root(Vec & q, Vec & v, const RowQ & rq, const RowV & rv)
    {
      q.segment<7>(root_q_) = rq.transpose();
      v.segment<6>(root_v_) = rv.transpose();
    }

    std::atomic<bool> busy_{false}; // Busy
    std::uint64_t calls_ = 0;       // entries so far (Busy)
    pin::Model model_;
    pin::Data data_;
    std::vector<Loop> loops_;
    // each loop's columns of J that can be non-zero: the v indices of its two joints' paths
    // from the root, ascending (all of them where the model has mimic joints)
    std::vector<IVec> loop_cols_;
    int nc_ = 0;
    Mat jac6a_, jac6b_, jac_, system_, jf_, dint_, jpt_;
    Vec taup_, lambda_;
    Eigen::PartialPivLU<Mat> lu_;
    Eigen::CompleteOrthogonalDecomposition<Mat> cod_; // solve_free's, overdetermined jf_
    // the passive rows of the force system for the last (actuated, root) sets
    IVec last_actuated_, last_root_;
    std::vector<Eigen::Index> passive_;
    bool block_triangular_ = false, passive_ready_ = false;
    // the force system J_P^T lambda = tau_P's block-triangular form at the loops' granularity
    // (build_force_blocks), where it has more than one block: active
    struct ForceBlocks
    {
      std::vector<std::vector<int>> touch; // per passive row k, then actuated, then root: the loops moving it
      std::vector<int> match;              // per passive row k: the loop whose block takes its equation
      std::vector<std::vector<int>> loops; // per block, in solving order: its loops
      std::vector<std::vector<Eigen::Index>> rows; // per block: its equations (passive rows k)
      std::vector<int> block_of, offset;   // per loop: its block, its first unknown there
      std::vector<Eigen::Index> loop_row;  // per loop: its first closure row
      std::vector<Eigen::PartialPivLU<Mat>> lu;
      Mat a;
      Vec rhs;
      bool active = false;
    } force_blocks_;
    int force_blocks_ran_ = 0; // n_force_blocks
    Vec rhs_, x_, zero_v_, tau_;
    IdResult scratch_;
    struct ProjectBuffers // project()'s work space
    {
      Mat jf;
      Vec dv, q_new, res_new, step;
      Eigen::CompleteOrthogonalDecomposition<Mat> cod;
      Mat jjt;
      Eigen::LLT<Mat> llt;
    } project_;
    // plant (init_plant)
    std::unique_ptr<PlantState, PlantDeleter> plant_;
    int root_q_ = 0, root_v_ = 0, root_joint_ = -1;
    Eigen::Index n_actuated_ = 0; // the plant's actuated set (init_plant)
    struct StepSettings
    {
      IVec free; // v indices but the root's
      double h = 1e-4, projection_tol = 1e-12, max_drift = 1e-6;
      // the tableau (init_plant): a, b, b_denominator as given; stage i's row on the
      // half-step grid 2 c_i (0, 1, 2)
      RowMat a;
      Vec b;
      double b_denominator = 1.0;
      std::vector<int> c_row;
      // steps()' work space: the stages' accelerations k_i and increment rates r_i
      std::vector<Vec> ks, rs;
      Vec theta, dv, q_stage, v_stage;
      // the joints whose configuration is not Euclidean (theta_rate), root excluded
      std::vector<int> free_flyers; // first velocity index of each free-flyer joint
      std::vector<int> others;      // joint ids of the other non-Euclidean joints
      Mat dint;
      // the reduced steps' last end-state gap was above projection_tol (steps(): where it
      // was not, the next end state's part at q is formed before its gap)
      bool projected = false;
    } step_;
  };

} // namespace itd_pin_core
