// The web form at GET /: one page, no build step, no external assets. It talks to the same
// API a script would, with the token the user pastes (kept in the browser's localStorage).
#include "api/web_form.h"

#include <string_view>

namespace handkin::api {

std::string_view WebFormHtml() {
  static constexpr std::string_view kHtml = R"html(<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>handkin</title>
<style>
 body{font-family:system-ui,sans-serif;max-width:52rem;margin:2rem auto;padding:0 1rem;color:#222}
 section{border:1px solid #ccc;border-radius:6px;padding:1rem;margin:1rem 0}
 h1{font-size:1.4rem} h2{font-size:1.1rem;margin-top:0}
 input,select,button{font:inherit;margin:.2rem 0} progress{width:100%}
 table{border-collapse:collapse;width:100%} td,th{border-bottom:1px solid #eee;text-align:left;padding:.2rem}
 .err{color:#b00020;white-space:pre-wrap} code{background:#f4f4f4;padding:0 .2rem}
</style></head><body>
<h1>handkin: a skeletal hand model from MRI postures</h1>
<section><h2>1. Token</h2>
 <input id="token" size="70" placeholder="hk_... (handkin user add NAME)">
 <button onclick="saveToken()">Use</button></section>
<section><h2>2. Hand</h2>
 <input id="handName" placeholder="name"> reference posture <input id="ref" value="p00" size="6">
 <button onclick="createHand()">Create</button> or id <input id="hand" size="34">
 <button onclick="loadHand()">Open</button><div id="handInfo"></div></section>
<section><h2>3. Postures</h2>
 <p>Files named <code>p03_labels.nii.gz</code> and <code>p03_image.nii.gz</code> (any of .nii, .nii.gz, .nrrd, .seg.nrrd) go to posture <code>p03</code>.</p>
 <p>Segment one posture only: upload the reference posture's labels and image, and just the image of every other posture. Their bones are found in the images, and each gets a propagated label map (the reference's bones carried by their poses) to check in 3D Slicer or ITK-SNAP; a corrected label map uploaded for a posture replaces it and registers that posture again.</p>
 <p>mapping <input id="mapping" size="40" placeholder="default MC1:1,PP1:2,... or MC1:7,PP1:12,...">
 <label><input type="checkbox" id="otherBackground"> the label maps hold other structures (carpals, forearm, skin): read them as background</label>
 <button onclick="useMapping()">Use for this hand</button> <span id="mappingInfo"></span></p>
 <p>or the label table of your tool (ITK-SNAP, 3D Slicer, FreeSurfer) <input type="file" id="labelTable">
 <button onclick="useLabelTable()">Use for this hand</button> <span id="tableInfo"></span></p>
 <input type="file" id="files" multiple> <button onclick="uploadAll()">Upload</button>
 <progress id="upProgress" value="0" max="1"></progress><div id="upStatus"></div>
 <table id="postures"></table></section>
<section><h2>4. Registration</h2>
 <button onclick="startJob('registrations', {})">Register all new postures</button>
 <progress id="regProgress" value="0" max="1"></progress><div id="regStatus"></div></section>
<section><h2>5. Model</h2>
 preset <select id="preset"><option>simple</option><option selected>intermediate</option><option>complex</option></select>
 <button onclick="startFit()">Fit</button>
 <progress id="fitProgress" value="0" max="1"></progress><div id="fitStatus"></div>
 <div id="model"></div></section>
<section><h2>6. Motion capture (optional)</h2>
 <p>A TRC or CSV file with three markers per segment (<code>PP2_1</code>..<code>PP2_3</code>, the palm <code>PALM_1</code>..<code>PALM_3</code>).
 Reference frame <input id="mocapRef" value="1" size="5"> posture frames <input id="mocapFrames" placeholder="all others" size="20"></p>
 <input type="file" id="mocapFile"> <button onclick="uploadMocap()">Upload and fit the MoCap model</button>
 <progress id="mocapProgress" value="0" max="1"></progress><div id="mocapStatus"></div>
 <div id="comparison"></div></section>
<div id="error" class="err"></div>
<script>
const $ = id => document.getElementById(id);
$('token').value = localStorage.getItem('handkin-token') || '';
function saveToken() { localStorage.setItem('handkin-token', $('token').value.trim()); }
function headers(extra) { return Object.assign({'Authorization': 'Bearer ' + $('token').value.trim()}, extra || {}); }
async function call(method, path, body) {
  const r = await fetch(path, {method, headers: headers({'Content-Type': 'application/json'}),
                               body: body === undefined ? undefined : JSON.stringify(body)});
  const j = r.status === 204 ? {} : await r.json();
  if (!r.ok) { $('error').textContent = (j.title || r.status) + ': ' + (j.detail || ''); throw j; }
  $('error').textContent = ''; return j;
}
async function createHand() {
  const h = await call('POST', '/v1/hands', {name: $('handName').value || 'hand', reference_posture: $('ref').value});
  $('hand').value = h.id; await loadHand();
}
let loadedHand = '';  // the hand the postures table shows
async function loadHand() {
  const h = await call('GET', '/v1/hands/' + $('hand').value);
  loadedHand = h.id;
  $('handInfo').textContent = h.name + ' (reference ' + h.reference_posture + ')';
  const p = await call('GET', '/v1/hands/' + h.id + '/postures');
  $('postures').innerHTML = '<tr><th>posture</th><th>labels</th><th>image</th><th>bones</th><th>poses</th><th>problems</th></tr>' +
    p.postures.map(x => '<tr><td>' + x.name + '</td><td>' + (x.labels ? 'yes' : x.propagated_labels ?
      '<button onclick="downloadPropagated(\'' + x.name + '\')">propagated</button>' : '-') + '</td><td>' + (x.image ? 'yes' : '-') +
      '</td><td>' + Object.keys((x.ingest || {}).bones || {}).length + '</td><td>' + x.registered_bones +
      '</td><td>' + ((x.ingest || {}).problems || []).join('; ') + '</td></tr>').join('');
}
// The propagated label map of a posture registered from its image alone, saved as a file
// (fetched with the token: a plain link would not carry it).
async function downloadPropagated(posture) {
  const r = await fetch('/v1/hands/' + loadedHand + '/postures/' + posture + '/labels?propagated=1', {headers: headers()});
  if (!r.ok) { const j = await r.json().catch(() => ({})); $('error').textContent = (j.title || r.status) + ': ' + (j.detail || ''); return; }
  const a = document.createElement('a');
  a.href = URL.createObjectURL(await r.blob()); a.download = posture + '_propagated_labels.nii.gz'; a.click();
}
function upload(file, path) {
  return new Promise((resolve, reject) => {
    const x = new XMLHttpRequest(); x.open('PUT', path);
    x.setRequestHeader('Authorization', 'Bearer ' + $('token').value.trim());
    x.upload.onprogress = e => { if (e.lengthComputable) { $('upProgress').max = e.total; $('upProgress').value = e.loaded; } };
    x.onload = () => x.status < 300 ? resolve(x.responseText) : reject(JSON.parse(x.responseText));
    x.onerror = () => reject({title: 'network error'}); x.send(file);
  });
}
// The mapping and the other-structures choice as the hand's own: every upload without
// them uses it, and the postures already stored are read again.
async function useMapping() {
  const spec = [$('mapping').value.trim(), $('otherBackground').checked ? 'other=background' : '']
      .filter(x => x).join(';');
  const a = await call('PUT', '/v1/hands/' + $('hand').value + '/label-mapping',
                       {label_mapping: spec || null});
  $('mappingInfo').textContent = (a.label_mapping || 'default labels') + ', ' +
      a.reingested_postures + ' postures read again';
  await loadHand();
}
async function useLabelTable() {
  const f = $('labelTable').files[0];
  if (!f) return;
  try {
    const a = JSON.parse(await upload(f, '/v1/hands/' + $('hand').value + '/label-table'));
    const t = a.label_table;
    $('tableInfo').textContent = t.bones.map(b => b.value + ' ' + b.name + ' = ' + b.bone).join('; ') +
      (t.others.length ? '; other: ' + t.others.map(o => o.value + ' ' + o.name).join(', ') : '');
    await loadHand();
  } catch (e) { $('error').textContent = f.name + ': ' + (e.detail || e.title); }
}
async function uploadAll() {
  const files = [...$('files').files];
  for (const [i, f] of files.entries()) {
    const m = f.name.match(/^(.+?)[_-](labels|image)\.(nii|nii\.gz|nrrd|seg\.nrrd)$/);
    if (!m) { $('error').textContent = f.name + ': name it POSTURE_labels.nii.gz or POSTURE_image.nii.gz'; continue; }
    $('upStatus').textContent = 'uploading ' + f.name + ' (' + (i + 1) + '/' + files.length + ')';
    const q = new URLSearchParams();
    if (m[2] === 'labels' && $('mapping').value) q.set('labels', $('mapping').value);
    if (m[2] === 'labels' && $('otherBackground').checked) q.set('other', 'background');
    const query = q.toString() ? '?' + q.toString() : '';
    try { await upload(f, '/v1/hands/' + $('hand').value + '/postures/' + m[1] + '/' + m[2] + query); }
    catch (e) { $('error').textContent = f.name + ': ' + (e.detail || e.title); }
  }
  $('upStatus').textContent = 'done'; await loadHand();
}
async function poll(job, bar, status) {
  while (true) {
    const j = await call('GET', '/v1/jobs/' + job);
    $(bar).max = Math.max(1, j.progress.total); $(bar).value = j.progress.done;
    $(status).textContent = j.state + ' ' + j.progress.done + '/' + j.progress.total + ' ' + j.progress.message;
    if (['succeeded', 'failed', 'cancelled'].includes(j.state)) {
      if (j.error) $(status).textContent += ': ' + j.error.detail;
      return j;
    }
    await new Promise(r => setTimeout(r, 1000));
  }
}
async function startJob(what, body) {
  const j = await call('POST', '/v1/hands/' + $('hand').value + '/' + what, body);
  await poll(j.id, 'regProgress', 'regStatus'); await loadHand();
}
let mriModel = null;
async function uploadMocap() {
  const f = $('mocapFile').files[0];
  if (!f) { $('error').textContent = 'choose a TRC or CSV file'; return; }
  let q = '?reference_frame=' + encodeURIComponent($('mocapRef').value.trim());
  if ($('mocapFrames').value.trim()) q += '&frames=' + encodeURIComponent($('mocapFrames').value.trim());
  const r = await fetch('/v1/hands/' + $('hand').value + '/mocap' + q, {method: 'PUT', headers: headers(), body: f});
  const m = await r.json();
  if (!r.ok) { $('error').textContent = (m.title || r.status) + ': ' + (m.detail || ''); return; }
  $('mocapStatus').textContent = m.segments.length + ' segments, ' + m.postures.length + ' postures' +
    (m.skipped.length ? '; skipped: ' + m.skipped.join('; ') : '');
  const j = await call('POST', '/v1/hands/' + $('hand').value + '/models', {source: 'mocap'});
  const done = await poll(j.id, 'mocapProgress', 'mocapStatus');
  if (done.state !== 'succeeded') return;
  if (!mriModel) { $('comparison').textContent = 'MoCap model ' + done.result.model + ' fitted; fit the MRI model (5.) to compare.'; return; }
  const c = await fetch('/v1/models/' + mriModel + '/comparison?format=html&mocap=' + done.result.model, {headers: headers()});
  $('comparison').innerHTML = await c.text();
}
async function startFit() {
  const j = await call('POST', '/v1/hands/' + $('hand').value + '/models', {preset: $('preset').value});
  const done = await poll(j.id, 'fitProgress', 'fitStatus');
  if (done.state !== 'succeeded') return;
  const m = await call('GET', '/v1/models/' + done.result.model);
  mriModel = m.id;
  const url = URL.createObjectURL(new Blob([JSON.stringify(m, null, 1)], {type: 'application/json'}));
  const rep = await fetch('/v1/models/' + m.id + '/report?format=html', {headers: headers()});
  const repUrl = URL.createObjectURL(new Blob([await rep.text()], {type: 'text/html'}));
  $('model').innerHTML = '<p>' + m.dof + ' DoF. <a download="model.json" href="' + url + '">Download the model JSON</a> · <a target="_blank" href="' + repUrl + '">Open the report</a> · <a target="_blank" id="viewer" href="/v1/models/' + encodeURIComponent(m.id) + '/viewer">Open the 3D viewer</a> · <a href="#" id="osim">Download the OpenSim bundle</a></p><table><tr><th>joint</th><th>type</th><th>rot. deg</th><th>trans. mm</th></tr>' +
    m.joints.filter(x => x.fitted).map(x => '<tr><td>' + x.name + '</td><td>' + x.type + '</td><td>' +
      x.discrepancy.rot_mean_deg.toFixed(2) + '</td><td>' + x.discrepancy.trans_mean_mm.toFixed(2) + '</td></tr>').join('') + '</table>';
  // The bundle needs the bearer token, so it is fetched, then handed to the browser.
  $('osim').onclick = async (e) => {
    e.preventDefault();
    const r = await fetch('/v1/models/' + m.id + '/osim', {headers: headers()});
    if (!r.ok) { alert((await r.json()).detail); return; }
    const a = document.createElement('a');
    a.href = URL.createObjectURL(await r.blob());
    a.download = 'handkin_' + m.id + '.osim.zip';
    a.click();
  };
}
</script></body></html>
)html";
  return kHtml;
}

}  // namespace handkin::api
