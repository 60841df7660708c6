function legs_example(states_file, terms_file)
% LEGS_EXAMPLE  Evaluate one's own leg kinematics on pkm-xval states; write a terms file.
%
%   legs_example('states.mat', 'legs.mat')
%   % then, in a shell:  pkm-xval check --terms legs.mat --states states.mat
%
% The "own model" here is the paper's leg kinematics as printed (Eqs. 2, 4, 5):
% leg lengths L (Eq. 2), the platform angular-velocity map J_w = e4_cross / l4
% (Eq. 4, which assumes the platform does not spin about e4) and the leg
% Jacobian J with rows J_i = e_i' (E3 - a_i_cross J_w). Runs in MATLAB and
% GNU Octave (>= 7, for jsondecode); reads and writes MATLAB .mat files.

D = load(states_file);                  % struct 'states' + char 'pkm_xval_metadata'
S = D.states;                           % column vectors state_id, x, y, z, vx, ..., az (SI)
meta = jsondecode(D.pkm_xval_metadata);
p = meta.parameters;                    % mechanism parameters, SI (p.a, p.b in m, ...)

n = numel(S.state_id);
L = zeros(n, 3);                        % columns L_1 .. L_3
J = zeros(n, 9);                        % columns J_1_1, J_1_2, ..., J_3_3 (C order: row-major)
Jw = zeros(n, 9);                       % columns J_w_1_1 .. J_w_3_3
for k = 1:n
  r = [S.x(k); S.y(k); S.z(k)];
  [Lk, Jk, Jwk] = paper_legs(r, p);
  L(k, :) = Lk.';
  J(k, :) = reshape(Jk.', 1, 9);        % transpose first: MATLAB's reshape is column-major
  Jw(k, :) = reshape(Jwk.', 1, 9);
end

T = struct();
T.state_id = S.state_id;                % the key pkm-xval joins on
T = add_columns(T, 'L', L, 3);
T = add_columns(T, 'J', J, [3 3]);
T = add_columns(T, 'J_w', Jw, [3 3]);
save(terms_file, '-struct', 'T', '-v7');
end


function [L, J, Jw] = paper_legs(r, p)
% Eqs. (1), (2), (4), (5) as printed: r = r_A in {B}, m.
s = sin(pi / 6);
c = cos(pi / 6);
tri = [-1 0 0; s -c 0; s c 0];           % Eq. (1), one joint per row
l4 = norm(r);
e4 = r / l4;
beta = asin(e4(1));
alpha = atan2(-e4(2), e4(3));
R = rot_x(alpha) * rot_y(beta);           % platform orientation (UP leg)
Jw = skew(e4) / l4;                       % Eq. (4)
L = zeros(3, 1);
J = zeros(3, 3);
for i = 1:3
  ai = R * (p.a * tri(i, :).');
  d = r + ai - p.b * tri(i, :).';        % l_i e_i = r_A + a_i - b_i (Eq. 2)
  L(i) = norm(d);
  e = d / L(i);
  J(i, :) = e.' * (eye(3) - skew(ai) * Jw);
end
end


function T = add_columns(T, name, X, dims)
% Column k of X becomes field NAME_i_j (1-based indices, C order, last fastest).
for k = 1:prod(dims)
  sub = cell(1, numel(dims));
  [sub{end:-1:1}] = ind2sub(fliplr(dims), k);  % fliplr: the first index runs slowest
  T.([name sprintf('_%d', sub{:})]) = X(:, k);
end
end


function S = skew(v)
S = [0 -v(3) v(2); v(3) 0 -v(1); -v(2) v(1) 0];
end


function R = rot_x(t)
R = [1 0 0; 0 cos(t) -sin(t); 0 sin(t) cos(t)];
end


function R = rot_y(t)
R = [cos(t) 0 sin(t); 0 1 0; -sin(t) 0 cos(t)];
end
