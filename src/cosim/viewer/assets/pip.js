// ------------------------------------------------------------------ picture-in-picture plot
// (appended to viewer.js; the video's, cosim.videoMode(caption, kind)): the run's joints or
// its chambers' cap pressures over the whole run in the view's corner, a cursor at the time
// shown and a dot on each curve there.
const PIP_COLORS = ['#ef5350', '#42a5f5', '#66bb6a', '#ffca28', '#ce93d8'];
let pip = null;
function pipSeries(kind) {
  if (kind === 'joints') {
    return { label: 'joints (rad; extension m)', names: M.joints, get: (k, j) => F.q[k * 5 + j] };
  }
  const acts = kind === 'pressures' ? M.actuators.filter((a) => F.p && F.p[a]) : [];
  if (!acts.length) return null;
  return { label: 'cap pressures (MPa)', names: acts, get: (k, j) => F.p[acts[j]].A[k] };
}
function pipShow(kind) { // false: the run has no such signals
  const s = pipSeries(kind);
  if (!s) return false;
  const W = Math.round(Math.min(420, 0.3 * view.clientWidth)), H = Math.round(0.45 * W); // CSS px
  const cv = document.createElement('canvas');
  cv.id = 'pip'; cv.width = 2 * W; cv.height = 2 * H; cv.style.width = `${W}px`; cv.style.height = `${H}px`;
  view.appendChild(cv);
  let lo = kind === 'pressures' ? 0 : Infinity, hi = -Infinity;
  for (let k = 0; k < F.t.length; k++) {
    for (let j = 0; j < s.names.length; j++) {
      const v = s.get(k, j);
      if (v != null) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
    }
  }
  if (!(hi > lo)) hi = lo + 1;
  pip = { s, cv, lo, hi, W, H };
  return true;
}
afterRender.push((t) => {
  if (!pip) return;
  const { s, cv, lo, hi, W, H } = pip, g = cv.getContext('2d');
  const L = 44, R = 10, T = 30, B = 18, t0 = F.t[0], t1 = Math.max(duration(), t0 + 1e-6);
  const x = (tt) => L + (tt - t0) / (t1 - t0) * (W - L - R), y = (v) => T + (hi - v) / (hi - lo) * (H - T - B);
  g.setTransform(2, 0, 0, 2, 0, 0);
  g.clearRect(0, 0, W, H);
  g.fillStyle = 'rgba(20, 26, 31, 0.78)'; g.fillRect(0, 0, W, H);
  g.strokeStyle = '#546e7a'; g.lineWidth = 1; g.strokeRect(L, T, W - L - R, H - T - B);
  g.font = '11px sans-serif'; g.fillStyle = '#cfd8dc';
  g.fillText(s.label, 6, 12);
  g.fillText(fmt(hi, 1), 4, T + 8); g.fillText(fmt(lo, 1), 4, H - B);
  g.fillText(`${fmt(t0, 0)} s`, L, H - 5); g.fillText(`${fmt(t1, 0)} s`, W - R - 34, H - 5);
  let lx = 6;
  s.names.forEach((n, j) => { g.fillStyle = PIP_COLORS[j % 5]; g.fillText(n, lx, 25); lx += g.measureText(n).width + 10; });
  const k1 = F.t.length;
  let kNow = 0; // the last frame at or before t
  while (kNow + 1 < k1 && F.t[kNow + 1] <= t) kNow++;
  s.names.forEach((n, j) => {
    g.strokeStyle = PIP_COLORS[j % 5]; g.lineWidth = 1.4; g.beginPath();
    let pen = false;
    for (let k = 0; k < k1; k++) {
      const v = s.get(k, j);
      if (v == null) { pen = false; continue; }
      if (pen) g.lineTo(x(F.t[k]), y(v)); else { g.moveTo(x(F.t[k]), y(v)); pen = true; }
    }
    g.stroke();
    const v = s.get(kNow, j);
    if (v != null) { g.fillStyle = PIP_COLORS[j % 5]; g.beginPath(); g.arc(x(t), y(v), 3, 0, 2 * Math.PI); g.fill(); }
  });
  g.strokeStyle = '#ffffff'; g.lineWidth = 2; g.beginPath(); g.moveTo(x(t), T); g.lineTo(x(t), H - B); g.stroke();
});
