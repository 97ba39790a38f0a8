"""The reference firmware, fused: the fast path of ``firmware.ReferenceFirmware``.

``FusedFirmware`` is what the rig runs (the ``ref`` target, ``hil emulate``): the
thesis's control loop behind ``step(frame) → command``.

One step, in the thesis's order (3.2): line position (2.1–2.4) → wheel speeds
(2.14) → odometry (3.6–3.8) → line point (3.9) → curvature form and storage
(3.2–3.7, mapping lap) or self-localisation on the profile (fast lap) → line PID
(2.16/2.20) → wheel-speed targets → wheel PI (2.15) → voltages clamped to the
measured V_bat keeping the turn first → duty = V / V_bat · 10000.

Why it is written as one loop. The budget is 20 µs per control step for world,
firmware and recording together (docs/benchmarks.md, The performance budget). In closed loop the world
step between two firmware steps evicts the firmware's bytecode and objects from the
CPU caches, so every bytecode, call, attribute and object the step touches costs
1.5–2× what a tight benchmark shows (docs/firmware.md, Performance). The step is
the body of one generator, ``_control_loop``: the controller state (wheel-speed windows,
pose, PID and PI integrators, lap state) lives in its local variables, the thesis's
small per-equation functions are inlined (equation numbers in the comments), and
only the rare events (a map sample, several lines under the bar) call out.

The same arithmetic, operation by operation, is written one equation per function
in ``line_position``, ``wheel_speed``, ``odometry``, ``controllers`` and ``mapping``,
and called in that order by ``firmware.ReferenceFirmware`` — the readable specification. The
tests hold this loop to bit-identical commands, telemetry and maps against it
(``tests/test_firmware_fused.py``): change the behaviour there first, then here.
"""

from __future__ import annotations

import math

from device_models.frames import ActuatorFrame, SensorFrame
from firmware_ref.config import FirmwareConfig
from firmware_ref.controllers import scheduled_kp
from firmware_ref.firmware import U32, ReferenceBase, map_dump, plan_from_map, run_out
from firmware_ref.interface import MODES, MapDump, Telemetry
from firmware_ref.line_position import live_normaliser, nearest_run, normalisation_terms, normaliser
from firmware_ref.mapping import LineCurvature, MapStore, map_capacity, path_curvature
from firmware_ref.profile import Profile
from firmware_ref.wheel_speed import WheelSpeed


class FirmwareHalted(RuntimeError):
    """A step raised; like an MCU after a hard fault, the firmware needs ``reset``."""


class FusedFirmware(ReferenceBase):
    """The reference firmware, its step fused into one generator for speed (modes: see ``ReferenceBase``).

    Its ``name`` stays ``firmware_ref`` (the identity stores and reports know it by)."""

    name = "firmware_ref"

    # ------------------------------------------------------------------ contract
    def reset(self, config: FirmwareConfig) -> None:
        self.config = config
        self._map = MapStore(map_capacity(config.map_budget_bytes))
        self._profile: Profile | None = None
        self._prof_s: list[float] = []
        self._prof_v: list[float] = []
        self._prof_k: list[float] = []
        self._prof_th: list[float] = []
        self._s_end = self._s_stop = 0.0
        self._stop0 = ""                        # the stop reason a mode starts with ("no_map")
        self._cmd = ActuatorFrame()
        self.telemetry = Telemetry()
        self._mode_request = ["idle"]           # read by the loop at its next step
        self._loop = loop = self._control_loop()
        next(loop)
        self._send = loop.send

    @property
    def _state(self) -> dict:
        """The loop's local variables after the last step (the firmware's RAM, for tests and
        debugging): e.g. ``lam`` (λ of 2.3), ``p`` (2.2), ``gyro_bias``, ``pid_integ``."""
        frame = self._loop.gi_frame
        return dict(frame.f_locals) if frame is not None else {}

    def set_mode(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
        self._stop0 = ""
        if mode == "mapping":
            self._map.clear()
            self._profile, self._prof_s, self._prof_v, self._prof_k, self._prof_th = None, [], [], [], []
        elif mode == "fast":
            self._plan()
        self._mode_request[:] = [mode]

    def step(self, frame: SensorFrame) -> ActuatorFrame:
        try:
            return self._send(frame)
        except StopIteration:
            raise FirmwareHalted("firmware_ref stopped after an error in an earlier step; call reset()") from None

    def export_map(self) -> MapDump:
        return map_dump(self._map, self._profile, self.config.offset_m)

    # ------------------------------------------------------------------ fast lap
    def _plan(self) -> None:
        """Fast lap: the velocity profile from the robot path of the last mapping lap (4.1, 4.2)."""
        self._profile = p = plan_from_map(self._map, self.config)
        if p is None:
            self._prof_s, self._prof_v, self._prof_k, self._prof_th = [], [], [], []
            self._stop0 = "no_map"
            return
        self._prof_s, self._prof_v, self._prof_k = p.s.tolist(), p.v.tolist(), p.k.tolist()
        self._prof_th = self._map.rth[:len(self._prof_s)].tolist()
        self._s_end, self._s_stop = run_out(self._prof_s[-1], self.config)

    # ------------------------------------------------------------------ the control tick
    def _control_loop(self):
        """The firmware's main loop: one iteration per sensor frame (``step``)."""
        c = self.config
        dt = c.dt_s
        cos, sin, round_, u32 = math.cos, math.sin, round, U32
        cmd, tel, request, store = self._cmd, self.telemetry, self._mode_request, self._map
        append_sample = store.append

        # line position (2.1–2.4)
        n = c.sensor_count
        invert = c.line_color == "black"
        u_max, pitch, thr, max_line = c.adc_max, c.sensor_pitch_m, c.line_threshold, c.max_line_sensors
        vertex_centroid = c.line_vertex_at == "centroid"
        lam = [1.0 / u_max] * n                 # λ of 2.3; uncalibrated: p = w / u_max
        C, G = normalisation_terms(lam, u_max, invert)
        # p[1..n] are the sensors (p[1] = thesis k = 1, the rightmost), p[0] = p[n+1] = 1 the
        # virtual background neighbours outside the bar (never < thr ≤ 1: no bounds checks)
        p: list[float] = [1.0] * (n + 2)
        h_edge = 0.5 * n * pitch
        h_quarter = 0.25 * h_edge
        centre = 0.5 * (n - 1)
        pitch_k = [0.0] + [pitch * (k - 0.5 * (n - 1)) for k in range(n)]   # d(k − ½(n+1)) of 2.4
        h_line, turn = 0.0, 0
        cal_sum = [0] * n
        cal_n = gyro_sum = gyro_n = 0
        gyro_bias = 0.0                         # mean z rate over the calibration (digits)

        # wheel speeds (2.14): a·S1 − b·S0 on the unwrapped counts, one ring index for both wheels.
        # Readings, increments, counts and the sums S0, S1 are integers kept in floats (one
        # int → float conversion per wheel and step, the rest float arithmetic, which CPython
        # specialises): exact below 2⁵³ (S1 ≈ m² counts: 10⁸ km of travel), so every result is
        # that of the integers.
        m = c.speed_window
        m1_f = float(m - 1)
        mpc = c.metres_per_count
        ws = WheelSpeed(m, dt, mpc)
        a_ls, b_ls = ws.a, ws.b
        next_head = list(range(1, m)) + [0]

        # battery, odometry, map, controllers
        vbat_scale = c.adc_ref_v / c.vbat_adc_max * c.vbat_divider
        vbat_min, vbat_nominal = c.vbat_min_v, c.vbat_nominal_v
        wheel_base, midpoint = c.wheel_base_m, c.odometry == "midpoint"
        gyro_on = c.gyro_heading
        gyro_k = c.gyro_dps_per_digit * math.pi / 180.0 * dt
        offset, v_map, duty_max = c.offset_m, c.mapping_speed_mps, float(c.duty_max)
        lost_stop, dv_max = c.lost_stop_s, c.max_accel_mps2 * dt
        neg_dv_max = -dv_max
        capacity, thin = store.capacity, store.thin
        ff_base = c.wheel_base_m if c.curvature_feedforward else 0.0     # u_ff = v·K̄·L
        rs_gain, rs_k_min, rs_max = c.resync_gain, c.resync_min_curvature, c.resync_max_step_m
        resync, neg_rs_k_min, neg_rs_max = rs_gain != 0.0, -rs_k_min, -rs_max
        curv = LineCurvature()
        pid_kp = scheduled_kp(c.line_kp, c.tuned_offset_m, c.offset_m, c.offset_scheduling)   # 2.20
        pid_ki_half_dt, pid_kd_rate = 0.5 * c.line_ki * dt, c.line_kd / dt
        pid_alpha = dt / (c.line_d_filter_s + dt)
        pid_i_lim, pid_u_lim = c.line_i_limit_mps, c.line_u_limit_mps
        neg_pid_i_lim, neg_pid_u_lim = -pid_i_lim, -pid_u_lim
        integrate = pid_ki_half_dt != 0.0       # k_i = 0 (the default): the integral stays exactly 0
        w_kp, w_ki_half_dt = c.wheel_kp, 0.5 * c.wheel_ki * dt

        frame = yield
        while True:
            # ---------------------------------------------------------- a mode starts from rest
            mode = request[0]
            request.clear()
            mapping, fast = mode == "mapping", mode == "fast"
            driving, calibrating = mapping or fast, mode == "calibrate"
            if calibrating:
                cal_sum = [0] * n
                cal_n = gyro_sum = gyro_n = 0
                normalise = live_normaliser(C, G, 1.0)     # λ changes every step
            else:
                normalise = normaliser(C, G, 1.0)
            stop = self._stop0
            prof_s, prof_v, prof_k, prof_th = self._prof_s, self._prof_v, self._prof_k, self._prof_th
            prof_last, s_end, s_stop = len(prof_s) - 1, self._s_end, self._s_stop
            prof_i, shift, k_here = 0, 0.0, 0.0
            spacing = c.map_spacing_m
            t0 = frame.t_us
            prev_l, prev_r = 0.0 + frame.enc_left, 0.0 + frame.enc_right   # rebase: window full of the first reading
            cnt_l = cnt_r = s0_l = s1_l = s0_r = s1_r = 0.0
            head = 0
            buf_l, buf_r = [0.0] * m, [0.0] * m
            x = y = theta = s_r = 0.0
            xl = yl = 0.0
            seg_T = seg_R = 0.0
            last_s = -math.inf                  # the first step stores the first map sample
            v_base = lost_s = 0.0
            pid_integ = pid_d = pid_e_prev = 0.0
            pid_have_prev = False
            i_l = e_prev_l = i_r = e_prev_r = 0.0
            tel.mode, tel.stop_reason = mode, stop
            brake = mode != "idle"

            while True:
                # ------------------------------------------------------ line position, 2.1–2.4
                p = normalise(frame.adc)                              # 2.1, 2.2
                ranked = p[:]
                ranked.sort()
                pmin = ranked[0]
                if pmin >= thr:                                       # line lost
                    found = crossing = measured = False
                    if not turn:
                        turn = 1 if h_line > h_quarter else (-1 if h_line < -h_quarter else 0)
                    h = turn * h_edge if turn else h_line
                else:
                    found = True
                    k = lo = hi = p.index(pmin)
                    while p[lo - 1] < thr:
                        lo -= 1
                    while p[hi + 1] < thr:
                        hi += 1
                    if ranked[hi - lo + 1] < thr:                     # more line sensors than this run
                        lo, hi, k = nearest_run(p[1:-1], thr, h_line / pitch + centre)
                        lo, hi, k = lo + 1, hi + 1, k + 1
                        pmin = p[k]
                    if hi - lo >= max_line:                           # wide reading
                        crossing, measured = True, False
                        right, left = lo == 1, hi == n
                        turn = 0 if right == left else (1 if left else -1)
                        h = turn * h_edge if turn else h_line
                    elif vertex_centroid:                             # 2.4 at the centroid's sensor
                        crossing, measured, turn = False, True, 0
                        num = den = 0.0
                        for i in range(lo - 1, hi + 2):
                            w = 1.0 - p[i]
                            if w > 0.0:
                                num += w * i
                                den += w
                        k = int(num / den + 0.5)
                        p_prev, p_next = p[k - 1], p[k + 1]
                        den = p_prev - 2.0 * p[k] + p_next
                        frac = 0.5 * (p_prev - p_next) / den if den > 1e-12 else 0.0
                        if frac > 0.5:
                            frac = 0.5
                        elif frac < -0.5:
                            frac = -0.5
                        h = h_line = pitch * frac + pitch_k[k]
                    else:                                             # 2.4 (p = 1 beyond the edges)
                        crossing, measured, turn = False, True, 0
                        p_prev, p_next = p[k - 1], p[k + 1]
                        den = p_prev - 2.0 * pmin + p_next
                        frac = 0.5 * (p_prev - p_next) / den if den > 1e-12 else 0.0
                        h = h_line = pitch * frac + pitch_k[k]

                # ------------------------------------------------------ wheel speeds, 2.14
                d = frame.enc_left - prev_l                         # count increment
                prev_l += d                                         # = this reading
                if d >= 32768.0:                                    # unwrapped into −32768..32767
                    d -= 65536.0
                elif d < -32768.0:
                    d += 65536.0
                cnt_l += d
                ds_l = d * mpc                                      # wheel travel, m
                old = buf_l[head]
                buf_l[head] = cnt_l
                s1_l += m1_f * cnt_l - s0_l + old                   # integers: exact in any order
                s0_l += cnt_l - old
                d = frame.enc_right - prev_r
                prev_r += d
                if d >= 32768.0:
                    d -= 65536.0
                elif d < -32768.0:
                    d += 65536.0
                cnt_r += d
                ds_r = d * mpc
                old = buf_r[head]
                buf_r[head] = cnt_r
                s1_r += m1_f * cnt_r - s0_r + old
                s0_r += cnt_r - old
                head = next_head[head]
                v_l = a_ls * s1_l - b_ls * s0_l
                v_r = a_ls * s1_r - b_ls * s0_r

                vbat = vbat_scale * frame.vbat_adc
                if vbat < vbat_min:
                    vbat = vbat_nominal

                if driving:
                    # -------------------------------------------------- odometry, 3.6–3.8
                    T = 0.5 * (ds_r + ds_l)                                          # 3.6
                    R = (frame.gyro[2] - gyro_bias) * gyro_k if gyro_on else (ds_r - ds_l) / wheel_base
                    th_prev = theta
                    theta = th_prev + R                                              # 3.8
                    cos_t, sin_t = cos(theta), sin(theta)
                    if midpoint:
                        mid = th_prev + 0.5 * R
                        x += T * cos(mid)
                        y += T * sin(mid)
                    else:
                        x += T * cos_t
                        y += T * sin_t
                    s_r += T                                                         # s_r of 3.7
                    if measured:                                                     # line point, 3.9
                        xl = x + offset * cos_t - h * sin_t
                        yl = y + offset * sin_t + h * cos_t
                    if mapping:
                        seg_T += T
                        seg_R += R
                        if s_r - last_s >= spacing:       # a map sample per spacing of travel
                            if last_s == -math.inf:
                                curv.reset(xl, yl, theta)
                                k_r = k_l = 0.0
                            else:
                                k_r = path_curvature(seg_T, seg_R)                   # 3.7
                                k_l = curv.add(xl, yl)                               # 3.2–3.5
                            if store.n == capacity:       # full: thin, double the spacing
                                thin()
                                spacing *= 2.0
                            append_sample((frame.t_us - t0) & u32, x, y, theta, s_r, k_r,
                                          xl, yl, curv.s, k_l, measured)
                            seg_T = seg_R = 0.0
                            last_s = s_r
                        v_goal = v_map
                    elif not prof_s:
                        v_goal = 0.0
                    else:                                 # where on the map (localisation.py)
                        s_loc = s_r + shift
                        if prof_i < prof_last and prof_s[prof_i + 1] <= s_loc:
                            while prof_i < prof_last and prof_s[prof_i + 1] <= s_loc:
                                prof_i += 1
                            k_i = prof_k[prof_i]
                            if resync and (k_i >= rs_k_min or k_i <= neg_rs_k_min):
                                d = (theta - prof_th[prof_i] - k_i * (s_loc - prof_s[prof_i])) / k_i
                                if d > rs_max:
                                    d = rs_max
                                elif d < neg_rs_max:
                                    d = neg_rs_max
                                shift += rs_gain * d
                                s_loc = s_r + shift
                        if s_loc < s_end:
                            k_here = prof_k[prof_i]
                            v_goal = prof_v[prof_i]
                        else:                             # past the map's end: run-out, then stop
                            k_here = 0.0
                            v_goal = v_map if s_loc < s_stop else 0.0
                    if found:
                        lost_s = 0.0
                    else:
                        lost_s += dt
                        if lost_s > lost_stop and not stop:
                            tel.stop_reason = stop = "line_lost"
                    if not stop:
                        if turn:
                            v_goal = 0.0                      # right angle / line lost: brake, pivot
                        dv = v_goal - v_base                  # base speed ramp, 4.2
                        if dv > dv_max:
                            dv = dv_max
                        elif dv < neg_dv_max:
                            dv = neg_dv_max
                        v_base += dv
                        # -------------------------------------------------- line PID, 2.16 / 2.20
                        if measured:
                            if pid_have_prev:
                                if integrate:
                                    pid_integ += pid_ki_half_dt * (h + pid_e_prev)
                                    if pid_integ > pid_i_lim:
                                        pid_integ = pid_i_lim
                                    elif pid_integ < neg_pid_i_lim:
                                        pid_integ = neg_pid_i_lim
                                pid_d += pid_alpha * (pid_kd_rate * (h - pid_e_prev) - pid_d)
                            pid_e_prev = h
                        else:
                            pid_d = 0.0
                        pid_have_prev = measured
                        u = pid_kp * h + pid_d + pid_integ + v_base * k_here * ff_base
                        if u > pid_u_lim:
                            u = pid_u_lim
                        elif u < neg_pid_u_lim:
                            u = neg_pid_u_lim
                        half_u = 0.5 * u
                        vt_l, vt_r = v_base - half_u, v_base + half_u
                        # -------------------------------------------------- wheel PI, 2.15 (trapezoid)
                        e = vt_l - v_l
                        cand_l = i_l + w_ki_half_dt * (e + e_prev_l)
                        e_prev_l = e
                        y_l = w_kp * e + cand_l
                        e = vt_r - v_r
                        cand_r = i_r + w_ki_half_dt * (e + e_prev_r)
                        e_prev_r = e
                        y_r = w_kp * e + cand_r
                        # steering priority: the difference up to ±V_bat, the common part what is left
                        dif = 0.5 * (y_r - y_l)
                        com = 0.5 * (y_r + y_l)
                        room = vbat - (dif if dif >= 0.0 else -dif)
                        if room >= 0.0 and -room <= com <= room:
                            volt_l, volt_r = y_l, y_r  # no clamp acts: exactly the PI outputs
                        else:
                            if dif > vbat:
                                dif = vbat
                            elif dif < -vbat:
                                dif = -vbat
                            room = vbat - (dif if dif >= 0.0 else -dif)
                            if com > room:
                                com = room
                            elif com < -room:
                                com = -room
                            volt_l, volt_r = com - dif, com + dif
                        # anti-windup: keep the integrator step unless the cut says it winds up
                        if volt_l < y_l:
                            if cand_l < i_l:
                                i_l = cand_l
                        elif volt_l > y_l:
                            if cand_l > i_l:
                                i_l = cand_l
                        else:
                            i_l = cand_l
                        if volt_r < y_r:
                            if cand_r < i_r:
                                i_r = cand_r
                        elif volt_r > y_r:
                            if cand_r > i_r:
                                i_r = cand_r
                        else:
                            i_r = cand_r
                        k_duty = duty_max / vbat
                        cmd.duty_left, cmd.duty_right = round_(volt_l * k_duty), round_(volt_r * k_duty)
                        cmd.brake = False
                        if v_base == 0.0 and fast and s_r + shift >= s_stop:
                            tel.stop_reason = stop = "map_end"
                    else:
                        u = vt_l = vt_r = v_base = 0.0
                        cmd.duty_left = cmd.duty_right = 0
                        cmd.brake = True
                else:
                    if calibrating:
                        # -------------------------------------------------- calibration, 2.3
                        for i, u in enumerate(frame.adc):
                            cal_sum[i] += (u_max - u) if invert else u
                        cal_n += 1
                        lam = [cal_n / w if w > 0 else 1.0 for w in cal_sum]
                        C[:], G[:] = normalisation_terms(lam, u_max, invert)
                        gyro_sum += frame.gyro[2]
                        gyro_n += 1
                        gyro_bias = gyro_sum / gyro_n
                    u = vt_l = vt_r = 0.0
                    cmd.duty_left = cmd.duty_right = 0
                    cmd.brake = brake

                t_rel = frame.t_us - t0                               # µs since the mode started, wrap-safe
                if t_rel < 0:
                    t_rel += 4294967296
                tel.t_s = 1e-6 * t_rel
                tel.h_m, tel.line_found, tel.crossing = h, found, crossing
                tel.x_m, tel.y_m = x, y
                tel.theta_rad, tel.s_m = theta, s_r
                tel.line_x_m, tel.line_y_m = xl, yl
                tel.v_base_mps, tel.u_line_mps = v_base, u
                tel.v_target_left_mps, tel.v_target_right_mps = vt_l, vt_r
                tel.v_est_left_mps, tel.v_est_right_mps = v_l, v_r
                tel.vbat_v = vbat
                frame = yield cmd
                if request:
                    break
