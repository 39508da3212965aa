-- Model v3 (MODEL.md §5.3 steps 3a and 4): contact bands found independently of the sweep grid,
-- the sustained rubbing speed, and which path produced each point's collision torque.
--
-- Sweeps computed before this migration keep their numbers; they get no bands (an empty list)
-- and no sustained speed, and their critical_rubbing_rpm keeps its model-v2 meaning (first grid
-- speed with contact, bisected against the one below). Their points were all computed without
-- the steady-whirl fast path: a point that touched, or whose linearised plate was unstable, was
-- simulated; the rest needed nothing.
ALTER TABLE sweep_results ADD COLUMN sustained_rubbing_rpm REAL;
ALTER TABLE sweep_results ADD COLUMN contact_bands TEXT NOT NULL DEFAULT '[]';
ALTER TABLE sweep_points ADD COLUMN rub_solver TEXT NOT NULL DEFAULT 'none'
    CHECK (rub_solver IN ('none', 'steady_whirl', 'simulated'));
UPDATE sweep_points SET rub_solver = 'simulated'
    WHERE contact = 1 OR torque_collision_peak_nm > 0 OR stability_margin_per_s > 0;
