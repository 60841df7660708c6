function mci_from_terms(states_file, terms_file, out_file)
% MCI_FROM_TERMS  Joint-space inertia M_CI = M J^-1 from exported J and M, per state.
%
%   mci_from_terms('states.csv', 'jm.csv', 'mci.csv')
%
% Reads a pkm-xval states file (pkm-xval states --out states.csv) and a terms
% file with the columns J_i_j (Ldot = J v_A) and M_i_j (the canonical actuator-
% space inertia A of tau = A vdot_A + b, kg), joins them on state_id, and writes
% state_id and M_CI_1_1 ... M_CI_3_3 (kg) to out_file, to be checked with
%
%   pkm-xval check --terms mci.csv --states states.csv
%
% Since A = J^-T M_red, the joint-space inertia J^-T M_red J^-1 of Eq. (32) is A J^-1.
% Plain MATLAB/Octave: no toolbox, no readtable (Octave has none); CSV files only.

S = read_pkm_csv(states_file);
T = read_pkm_csv(terms_file);
[found, row] = ismember(S.state_id, T.state_id);
if ~all(found)
  error('mci_from_terms:missing', 'state_id %d of %s is not in %s', ...
        S.state_id(find(~found, 1)), states_file, terms_file);
end
n = numel(S.state_id);
MCI = zeros(n, 9);
for k = 1:n
  r = row(k);
  J = zeros(3, 3);
  A = zeros(3, 3);
  for i = 1:3
    for j = 1:3
      J(i, j) = T.(sprintf('J_%d_%d', i, j))(r);
      A(i, j) = T.(sprintf('M_%d_%d', i, j))(r);
    end
  end
  Mci = A / J;                      % A J^-1 (Eq. 32)
  MCI(k, :) = reshape(Mci.', 1, 9); % C order: row 1 first, M_CI_1_1, M_CI_1_2, ...
end
fid = fopen(out_file, 'w');
if fid < 0
  error('mci_from_terms:open', 'cannot write %s', out_file);
end
names = cell(1, 9);
for i = 1:3
  for j = 1:3
    names{3 * (i - 1) + j} = sprintf('M_CI_%d_%d', i, j);
  end
end
fprintf(fid, 'state_id,%s\n', strjoin(names, ','));
for k = 1:n
  fprintf(fid, '%d', S.state_id(k));
  fprintf(fid, ',%.17g', MCI(k, :));
  fprintf(fid, '\n');
end
fclose(fid);
end


function T = read_pkm_csv(file_name)
% READ_PKM_CSV  Struct of column vectors from a pkm-xval CSV file (skips '#' lines).
fid = fopen(file_name, 'r');
if fid < 0
  error('read_pkm_csv:open', 'cannot read %s', file_name);
end
line = fgetl(fid);
while ischar(line) && (isempty(strtrim(line)) || line(1) == '#')
  line = fgetl(fid);
end
if ~ischar(line)
  fclose(fid);
  error('read_pkm_csv:header', '%s has no header line', file_name);
end
names = strsplit(strtrim(line), ',');
C = textscan(fid, repmat('%f', 1, numel(names)), 'Delimiter', ',');
fclose(fid);
T = struct();
for k = 1:numel(names)
  T.(names{k}) = C{k};
end
end
