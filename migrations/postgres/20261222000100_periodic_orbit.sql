-- Model v4 (MODEL.md §5.3 step 3b): a point's collision torque may come from a periodic orbit
-- solved by shooting, `rub_solver = 'periodic_orbit'`.
ALTER TABLE sweep_points DROP CONSTRAINT sweep_points_rub_solver_check;
ALTER TABLE sweep_points ADD CONSTRAINT sweep_points_rub_solver_check
    CHECK (rub_solver IN ('none', 'steady_whirl', 'periodic_orbit', 'simulated'));
